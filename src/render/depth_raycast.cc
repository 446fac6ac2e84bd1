#include "render/depth_raycast.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "offroad/error.h"
#include "render/renderer.h"

namespace offroad {
namespace {

// mjr_render sorts geoms with alpha below this into its transparent pass, drawn without depth writes.
constexpr float kOpaqueAlpha = 0.995f;
// Slack on the cell and triangle bounds of a heightfield hit (grid units and metres), so that a ray
// through a shared edge or vertex is not lost to rounding between the two sides.
constexpr double kEdgeSlack = 1e-9;

struct Vec3 {
  double x, y, z;
};

double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

// Into the frame of a geom: the transpose of its row-major world orientation.
Vec3 to_local(const mjtNum* mat, const Vec3& v) {
  return {mat[0] * v.x + mat[3] * v.y + mat[6] * v.z, mat[1] * v.x + mat[4] * v.y + mat[7] * v.z,
          mat[2] * v.x + mat[5] * v.y + mat[8] * v.z};
}

// The geom's colour as mjv_addGeoms' setMaterial picks it: its own unless that is MuJoCo's default
// grey and it has a material.
float geom_alpha(const mjModel* m, int g) {
  const float* rgba = m->geom_rgba + 4 * g;
  const int mat = m->geom_matid[g];
  const bool own = rgba[0] != 0.5f || rgba[1] != 0.5f || rgba[2] != 0.5f || rgba[3] != 1.0f || mat < 0;
  return own ? rgba[3] : m->mat_rgba[4 * mat + 3];
}

// Whether `p` (in the geom's frame) is strictly inside a closed primitive. From inside every face
// of it is a back face, which the observation frames cull: the geom is then invisible.
bool inside_primitive(int type, const mjtNum* size, const Vec3& p) {
  switch (type) {
    case mjGEOM_SPHERE: return dot(p, p) < size[0] * size[0];
    case mjGEOM_ELLIPSOID: {
      const double x = p.x / size[0], y = p.y / size[1], z = p.z / size[2];
      return x * x + y * y + z * z < 1.0;
    }
    case mjGEOM_CAPSULE: {
      const double z = std::clamp(p.z, -size[1], size[1]);
      return p.x * p.x + p.y * p.y + (p.z - z) * (p.z - z) < size[0] * size[0];
    }
    case mjGEOM_CYLINDER: return p.x * p.x + p.y * p.y < size[0] * size[0] && std::abs(p.z) < size[1];
    case mjGEOM_BOX: return std::abs(p.x) < size[0] && std::abs(p.y) < size[1] && std::abs(p.z) < size[2];
    default: return false;  // planes are open, meshes are not tested (mj_rayMesh hits either side)
  }
}

// The camera: eye, axes and the tangents of the pixel grid, as mjv_updateCamera and mjr_render's
// setView make them (in float, like the GL frustum).
struct PixelRays {
  Vec3 eye, right, up, forward;
  double tan_x = 0, tan_y = 0;  // half extent of the image plane at unit depth
  double near = 0, far = 0;
  int width = 0, height = 0;

  // The image-plane offsets at unit depth of the centre of column `col` (from the left) and row `row`
  // (from the top).
  double offset_x(int col) const { return (2.0 * (col + 0.5) / width - 1.0) * tan_x; }
  double offset_y(int row) const { return (1.0 - 2.0 * (row + 0.5) / height) * tan_y; }
  // The ray through the centre of pixel (row, col); its component along the optical axis is 1, so
  // the ray parameter is the depth.
  Vec3 direction(int row, int col) const {
    const double sx = offset_x(col), sy = offset_y(row);
    return {forward.x + sx * right.x + sy * up.x, forward.y + sx * right.y + sy * up.y,
            forward.z + sx * right.z + sy * up.z};
  }
};

PixelRays pixel_rays(const mjModel* m, const mjData* d, int camera, int width, int height) {
  PixelRays rays;
  const mjtNum* mat = d->cam_xmat + 9 * camera;
  const mjtNum* pos = d->cam_xpos + 3 * camera;
  rays.eye = {pos[0], pos[1], pos[2]};
  rays.right = {mat[0], mat[3], mat[6]};
  rays.up = {mat[1], mat[4], mat[7]};
  rays.forward = {-mat[2], -mat[5], -mat[8]};
  const float near = static_cast<float>(m->vis.map.znear * m->stat.extent);
  const float far = static_cast<float>(m->vis.map.zfar * m->stat.extent);
  const float top = near * std::tan(static_cast<float>(m->cam_fovy[camera]) * static_cast<float>(mjPI / 360.0));
  const float half_width = 0.5f * static_cast<float>(width) / static_cast<float>(height) * (top - -top);
  rays.tan_x = static_cast<double>(half_width) / near;
  rays.tan_y = static_cast<double>(top) / near;
  rays.near = near;
  rays.far = far;
  rays.width = width;
  rays.height = height;
  return rays;
}

// The tangent-space interval [lo, hi] of x / z covered by a disc of radius r at (x, z) seen from
// the origin, clamped to [-limit, limit]; false when it lies outside that range.
bool disc_tangents(double x, double z, double r, double limit, double& lo, double& hi) {
  const double d2 = x * x + z * z;
  if (d2 <= r * r || z <= 0) {
    // the eye is in the disc, or the disc is not wholly in front: no tight bound cheaply
    lo = -limit;
    hi = limit;
    return true;
  }
  const double theta = std::atan2(x, z), alpha = std::asin(r / std::sqrt(d2));
  lo = theta - alpha <= -0.5 * mjPI ? -limit : std::tan(theta - alpha);
  hi = theta + alpha >= 0.5 * mjPI ? limit : std::tan(theta + alpha);
  lo = std::max(lo, -limit);
  hi = std::min(hi, limit);
  return lo <= hi;
}

// The smallest ray parameter in [t0, t1] at which ray o + t d (grid units across, metres up) meets a
// front face of cell (row, col)'s two triangles. mjr_uploadHField draws each row as a strip that
// splits the cell along its diagonal from (col, row) to (col + 1, row + 1): with u, v the position
// in the cell, one triangle is u <= v (corners 00, 01, 11), the other u >= v (00, 10, 11).
double hit_cell(const float* data, double scale_z, int ncol, int row, int col, const Vec3& o, const Vec3& d,
                double t0, double t1) {
  const float* r0 = data + static_cast<size_t>(row) * ncol + col;
  const float* r1 = r0 + ncol;
  const double h00 = r0[0] * scale_z, h10 = r0[1] * scale_z, h01 = r1[0] * scale_z, h11 = r1[1] * scale_z;
  const double u0 = o.x - col, v0 = o.y - row;
  double best = std::numeric_limits<double>::infinity();
  // plane z = h00 + a_u u + a_v v; the ray meets it where f0 + t f1 = 0; front faces point up
  auto triangle = [&](double a_u, double a_v, bool lower) {
    const double f1 = d.z - a_u * d.x - a_v * d.y;
    if (!(f1 < 0)) return;
    const double t = -(o.z - h00 - a_u * u0 - a_v * v0) / f1;
    if (t < t0 - kEdgeSlack || t > t1 + kEdgeSlack || t >= best) return;
    const double u = u0 + t * d.x, v = v0 + t * d.y;
    if (lower ? u <= v + kEdgeSlack : u >= v - kEdgeSlack) best = t;
  };
  triangle(h11 - h01, h01 - h00, true);
  triangle(h10 - h00, h11 - h10, false);
  return best;
}

// A ray o + t d in a heightfield's grid space (grid units across, metres up), with the reciprocals of
// its horizontal direction (infinite along an axis it does not move on).
struct GridRay {
  Vec3 o, d;
  double inv_x, inv_y;
};

// Walks the cells of a grid with square cells of side `cell` (grid units, origin at the grid's
// corner `corner_x`, `corner_y`) that the ray crosses for t in [t0, t1], nearest first, calling
// visit(row, col, t_in, t_out) until it returns a finite parameter, which is returned (infinity
// when none does).
template <class Visit>
double walk_grid(int rows, int cols, double cell, double corner_x, double corner_y, const GridRay& r, double t0,
                 double t1, Visit&& visit) {
  const double inf = std::numeric_limits<double>::infinity();
  const double ox = r.o.x - corner_x, oy = r.o.y - corner_y;
  // truncation is the floor wherever the clamp keeps it (the entry point is on the grid, to rounding)
  int col = std::clamp(static_cast<int>((ox + t0 * r.d.x) / cell), 0, cols - 1);
  int row = std::clamp(static_cast<int>((oy + t0 * r.d.y) / cell), 0, rows - 1);
  const int step_col = r.d.x > 0 ? 1 : -1, step_row = r.d.y > 0 ? 1 : -1;
  const double delta_col = r.d.x != 0 ? cell * std::abs(r.inv_x) : inf;
  const double delta_row = r.d.y != 0 ? cell * std::abs(r.inv_y) : inf;
  double next_col = r.d.x != 0 ? ((col + (r.d.x > 0)) * cell - ox) * r.inv_x : inf;
  double next_row = r.d.y != 0 ? ((row + (r.d.y > 0)) * cell - oy) * r.inv_y : inf;
  double t = t0;
  for (;;) {
    const double t_out = std::min(std::min(next_col, next_row), t1);
    const double hit = visit(row, col, t, t_out);
    if (hit < inf || t_out >= t1) return hit;
    if (next_col < next_row) {
      col += step_col;
      t = next_col;
      next_col += delta_col;
      if (col < 0 || col >= cols) return inf;
    } else {
      row += step_row;
      t = next_row;
      next_row += delta_row;
      if (row < 0 || row >= rows) return inf;
    }
  }
}

// A heightfield geom in one frame: the camera's eye and axes in its grid space.
struct FieldView {
  const DepthRaycaster::Heightfield* field;
  const float* data;
  double scale_z;
  Vec3 eye, right, up, forward;
};

FieldView field_view(const mjModel* m, const mjData* d, const DepthRaycaster::Heightfield& f, const PixelRays& rays) {
  const mjtNum* pos = d->geom_xpos + 3 * f.geom;
  const mjtNum* mat = d->geom_xmat + 9 * f.geom;
  const mjtNum* size = m->hfield_size + 4 * f.hfield;
  // local frame, then grid units across: x = -size_x at column 0, +size_x at column ncol - 1
  const double gx = (f.ncol - 1) / (2.0 * size[0]), gy = (f.nrow - 1) / (2.0 * size[1]);
  auto grid = [&](const Vec3& v) {
    const Vec3 l = to_local(mat, v);
    return Vec3{l.x * gx, l.y * gy, l.z};
  };
  FieldView view{&f, m->hfield_data + m->hfield_adr[f.hfield], size[2], {}, grid(rays.right), grid(rays.up),
                 grid(rays.forward)};
  const Vec3 e = to_local(mat, {rays.eye.x - pos[0], rays.eye.y - pos[1], rays.eye.z - pos[2]});
  view.eye = {(e.x + size[0]) * gx, (e.y + size[1]) * gy, e.z};
  return view;
}

// The nearest front-face hit of the ray with image-plane offsets (sx, sy), t in [near, far].
double hit_heightfield(const FieldView& view, double sx, double sy, double near, double far) {
  const double inf = std::numeric_limits<double>::infinity();
  const DepthRaycaster::Heightfield& f = *view.field;
  GridRay r;
  r.o = view.eye;
  r.d = {view.forward.x + sx * view.right.x + sy * view.up.x, view.forward.y + sx * view.right.y + sy * view.up.y,
         view.forward.z + sx * view.right.z + sy * view.up.z};
  r.inv_x = 1.0 / r.d.x;
  r.inv_y = 1.0 / r.d.y;
  const double inv_z = 1.0 / r.d.z;
  // clip to the box of the surface
  double t0 = near, t1 = far;
  auto slab = [&](double origin, double step, double inv, double lo, double hi) {
    if (step == 0) {
      if (origin < lo || origin > hi) t1 = -inf;
      return;
    }
    double a = (lo - origin) * inv, b = (hi - origin) * inv;
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  };
  slab(r.o.x, r.d.x, r.inv_x, 0, f.ncol - 1);
  slab(r.o.y, r.d.y, r.inv_y, 0, f.nrow - 1);
  slab(r.o.z, r.d.z, inv_z, f.min_height, f.max_height);
  if (!(t0 <= t1)) return inf;
  const int cell_rows = f.nrow - 1, cell_cols = f.ncol - 1;
  constexpr int kBlock = DepthRaycaster::kBlock;
  // the lowest point of the ray over [a, b]
  auto ray_low = [&](double a, double b) { return r.o.z + (r.d.z < 0 ? b : a) * r.d.z; };
  return walk_grid(f.block_rows, f.block_cols, kBlock, 0, 0, r, t0, t1, [&](int brow, int bcol, double a, double b) {
    if (ray_low(a, b) > f.block_max[static_cast<size_t>(brow) * f.block_cols + bcol]) return inf;
    // the cells of this block, as a grid of its own
    const int row0 = brow * kBlock, col0 = bcol * kBlock;
    const int rows = std::min(kBlock, cell_rows - row0), cols = std::min(kBlock, cell_cols - col0);
    return walk_grid(rows, cols, 1.0, col0, row0, r, a, b, [&](int rr, int cc, double ta, double tb) {
      const int row = row0 + rr, col = col0 + cc;
      if (ray_low(ta, tb) > f.cell_max[static_cast<size_t>(row) * cell_cols + col]) return inf;
      return hit_cell(view.data, view.scale_z, f.ncol, row, col, r.o, r.d, ta, tb);
    });
  });
}

}  // namespace

DepthRaycaster::DepthRaycaster(const mjModel* model) : model_(model) {
  if (!model) throw std::logic_error("internal error: DepthRaycaster given a null model");
  for (int g = 0; g < model->ngeom; ++g) {
    if (std::clamp(model->geom_group[g], 0, mjNGROUP - 1) != kObservationGeomGroup) continue;
    if (geom_alpha(model, g) < kOpaqueAlpha) continue;
    const int type = model->geom_type[g];
    if (type == mjGEOM_HFIELD) {
      if (model->geom_dataid[g] < 0) continue;
      Heightfield f;
      f.geom = g;
      f.hfield = model->geom_dataid[g];
      f.nrow = model->hfield_nrow[f.hfield];
      f.ncol = model->hfield_ncol[f.hfield];
      if (f.nrow < 2 || f.ncol < 2) continue;  // draws no triangles
      bound_heightfield(f);
      heightfields_.push_back(std::move(f));
    } else if (type == mjGEOM_MESH) {
      if (model->geom_dataid[g] >= 0) primitives_.push_back(g);
    } else if (type == mjGEOM_PLANE || type == mjGEOM_SPHERE || type == mjGEOM_CAPSULE ||
               type == mjGEOM_ELLIPSOID || type == mjGEOM_CYLINDER || type == mjGEOM_BOX) {
      primitives_.push_back(g);
    }
  }
}

void DepthRaycaster::bound_heightfield(Heightfield& f) const {
  const float* data = model_->hfield_data + model_->hfield_adr[f.hfield];
  const float scale = static_cast<float>(model_->hfield_size[4 * f.hfield + 2]);
  const int rows = f.nrow - 1, cols = f.ncol - 1;
  f.cell_max.assign(static_cast<size_t>(rows) * cols, 0.0f);
  f.block_rows = (rows + kBlock - 1) / kBlock;
  f.block_cols = (cols + kBlock - 1) / kBlock;
  f.block_max.assign(static_cast<size_t>(f.block_rows) * f.block_cols, -std::numeric_limits<float>::infinity());
  f.min_height = std::numeric_limits<float>::infinity();
  f.max_height = -std::numeric_limits<float>::infinity();
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const float* a = data + static_cast<size_t>(r) * f.ncol + c;
      const float* b = a + f.ncol;
      const float hi = std::max({a[0], a[1], b[0], b[1]}) * scale;
      const float lo = std::min({a[0], a[1], b[0], b[1]}) * scale;
      f.cell_max[static_cast<size_t>(r) * cols + c] = hi;
      float& block = f.block_max[static_cast<size_t>(r / kBlock) * f.block_cols + c / kBlock];
      block = std::max(block, hi);
      f.min_height = std::min(f.min_height, lo);
      f.max_height = std::max(f.max_height, hi);
    }
  }
}

void DepthRaycaster::refresh_heightfield(int hfield_id) {
  if (hfield_id < 0 || hfield_id >= model_->nhfield)
    throw InputError("heightfield id " + std::to_string(hfield_id) + " is not in the model (it has " +
                     std::to_string(model_->nhfield) + ")");
  for (Heightfield& f : heightfields_)
    if (f.hfield == hfield_id) bound_heightfield(f);
}

Image DepthRaycaster::depth(const mjData* data, int width, int height, const std::string& camera) const {
  if (width <= 0 || height <= 0)
    throw InputError("depth size " + std::to_string(width) + "x" + std::to_string(height) + " must be positive");
  const int cam = mj_name2id(model_, mjOBJ_CAMERA, camera.c_str());
  if (cam < 0) throw InputError("camera '" + camera + "' is not in the model");
  const PixelRays rays = pixel_rays(model_, data, cam, width, height);

  Image image;
  image.width = width;
  image.height = height;
  image.channels = 1;
  image.data.assign(static_cast<size_t>(width) * height, static_cast<float>(rays.far));
  std::vector<double> best(image.data.size(), rays.far);

  for (const Heightfield& f : heightfields_) {
    const FieldView view = field_view(model_, data, f, rays);
    for (int row = 0; row < height; ++row)
      for (int col = 0; col < width; ++col) {
        double& b = best[static_cast<size_t>(row) * width + col];
        const double t = hit_heightfield(view, rays.offset_x(col), rays.offset_y(row), rays.near, b);
        if (t < b) b = t;
      }
  }

  const mjtNum eye[3] = {rays.eye.x, rays.eye.y, rays.eye.z};
  for (int g : primitives_) {
    const int type = model_->geom_type[g];
    const mjtNum* pos = data->geom_xpos + 3 * g;
    const mjtNum* mat = data->geom_xmat + 9 * g;
    const mjtNum* size = model_->geom_size + 3 * g;
    const Vec3 rel{pos[0] - eye[0], pos[1] - eye[1], pos[2] - eye[2]};
    if (inside_primitive(type, size, to_local(mat, {-rel.x, -rel.y, -rel.z}))) continue;
    // the pixels the geom's bounding sphere can cover (all of them for planes, rbound 0)
    int row_lo = 0, row_hi = height - 1, col_lo = 0, col_hi = width - 1;
    const double radius = model_->geom_rbound[g];
    if (type != mjGEOM_PLANE && radius > 0) {
      const double cx = dot(rel, rays.right), cy = dot(rel, rays.up), cz = dot(rel, rays.forward);
      if (cz - radius > rays.far || cz + radius < rays.near) continue;
      double x_lo, x_hi, y_lo, y_hi;
      if (!disc_tangents(cx, cz, radius, rays.tan_x, x_lo, x_hi)) continue;
      if (!disc_tangents(cy, cz, radius, rays.tan_y, y_lo, y_hi)) continue;
      // pixel centres: col + 0.5 = (x / tan_x + 1) width / 2, row + 0.5 = (1 - y / tan_y) height / 2
      col_lo = std::max(0, static_cast<int>(std::floor((x_lo / rays.tan_x + 1) * 0.5 * width - 0.5)));
      col_hi = std::min(width - 1, static_cast<int>(std::ceil((x_hi / rays.tan_x + 1) * 0.5 * width - 0.5)));
      row_lo = std::max(0, static_cast<int>(std::floor((1 - y_hi / rays.tan_y) * 0.5 * height - 0.5)));
      row_hi = std::min(height - 1, static_cast<int>(std::ceil((1 - y_lo / rays.tan_y) * 0.5 * height - 0.5)));
    }
    for (int row = row_lo; row <= row_hi; ++row)
      for (int col = col_lo; col <= col_hi; ++col) {
        const Vec3 dir = rays.direction(row, col);
        const mjtNum vec[3] = {dir.x, dir.y, dir.z};
        const double t = type == mjGEOM_MESH ? mj_rayMesh(model_, data, g, eye, vec)
                                             : mju_rayGeom(pos, mat, size, eye, vec, type);
        double& b = best[static_cast<size_t>(row) * width + col];
        if (t >= rays.near && t < b) b = t;
      }
  }
  for (size_t i = 0; i < best.size(); ++i) image.data[i] = static_cast<float>(best[i]);
  return image;
}

}  // namespace offroad
