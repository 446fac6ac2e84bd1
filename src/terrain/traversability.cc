#include "terrain/traversability.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace offroad {

namespace {
constexpr double kDeg = M_PI / 180.0;
// Obstacle distances beyond this do not change any decision, so the grid stores no more.
constexpr float kObstacleDistanceCap = 12.0f;

struct Bilinear {
  int ix, iy;
  double fx, fy;
};
Bilinear locate(const Heightmap& h, Vec2 p) {
  const double gx = std::clamp((p.x - h.x0) / h.cell, 0.0, h.nx - 1.0);
  const double gy = std::clamp((p.y - h.y0) / h.cell, 0.0, h.ny - 1.0);
  const int ix = std::min(static_cast<int>(gx), h.nx - 2), iy = std::min(static_cast<int>(gy), h.ny - 2);
  return {ix, iy, gx - ix, gy - iy};
}
}  // namespace

TraversabilityMap::TraversabilityMap(const Terrain& terrain, const TraversabilityOptions& options)
    : terrain_(&terrain), options_(options), nx_(terrain.heightmap.nx), ny_(terrain.heightmap.ny) {
  const Heightmap& h = terrain.heightmap;
  tan_grade_ = std::tan(options.max_grade_deg * kDeg);
  tan_side_ = std::tan(options.max_side_slope_deg * kDeg);
  // the steepest surface some heading can still take: full grade along, full side slope across
  tan_any_ = std::hypot(tan_grade_, tan_side_);
  const size_t n = static_cast<size_t>(nx_) * ny_;

  gradient_.resize(n);
  for (int iy = 0; iy < ny_; ++iy)
    for (int ix = 0; ix < nx_; ++ix) {
      const int xa = std::max(ix - 1, 0), xb = std::min(ix + 1, nx_ - 1);
      const int ya = std::max(iy - 1, 0), yb = std::min(iy + 1, ny_ - 1);
      gradient_[index(ix, iy)] = {(h.at(xb, iy) - h.at(xa, iy)) / ((xb - xa) * h.cell),
                                  (h.at(ix, yb) - h.at(ix, ya)) / ((yb - ya) * h.cell)};
    }

  // ditch cells: a sample well below the mean of its neighbours half a span away on some axis
  ditch_.assign(n, 0);
  const int r_axis = std::max(1, static_cast<int>(std::lround(0.5 * options.ditch_span_m / h.cell)));
  const int r_diag = std::max(1, static_cast<int>(std::lround(0.5 * options.ditch_span_m / (h.cell * std::sqrt(2.0)))));
  const int axes[4][2] = {{r_axis, 0}, {0, r_axis}, {r_diag, r_diag}, {r_diag, -r_diag}};
  for (int iy = 0; iy < ny_; ++iy)
    for (int ix = 0; ix < nx_; ++ix)
      for (const auto& a : axes) {
        const int x1 = ix + a[0], y1 = iy + a[1], x2 = ix - a[0], y2 = iy - a[1];
        if (x1 < 0 || x1 >= nx_ || x2 < 0 || x2 >= nx_ || y1 < 0 || y1 >= ny_ || y2 < 0 || y2 >= ny_) continue;
        if (0.5 * (h.at(x1, y1) + h.at(x2, y2)) - h.at(ix, iy) > options.ditch_drop_m) {
          ditch_[index(ix, iy)] = 1;
          break;
        }
      }

  ditch_inflated_ = ditch_;
  const int rc = static_cast<int>(std::ceil(options.ditch_clearance_m / h.cell));
  for (int iy = 0; iy < ny_; ++iy)
    for (int ix = 0; ix < nx_; ++ix) {
      if (!ditch_[index(ix, iy)]) continue;
      for (int dy = -rc; dy <= rc; ++dy)
        for (int dx = -rc; dx <= rc; ++dx) {
          const int x = ix + dx, y = iy + dy;
          if (x < 0 || x >= nx_ || y < 0 || y >= ny_) continue;
          if (std::hypot(dx, dy) * h.cell <= options.ditch_clearance_m + 1e-9) ditch_inflated_[index(x, y)] = 1;
        }
    }

  obstacle_distance_.assign(n, kObstacleDistanceCap);
  for (const auto& o : terrain.obstacles) {
    const double reach = std::max({o.size[0], o.size[1], 0.0}) * std::sqrt(2.0) + kObstacleDistanceCap;
    const int ix0 = std::max(0, static_cast<int>(std::floor((o.x - reach - h.x0) / h.cell)));
    const int ix1 = std::min(nx_ - 1, static_cast<int>(std::ceil((o.x + reach - h.x0) / h.cell)));
    const int iy0 = std::max(0, static_cast<int>(std::floor((o.y - reach - h.y0) / h.cell)));
    const int iy1 = std::min(ny_ - 1, static_cast<int>(std::ceil((o.y + reach - h.y0) / h.cell)));
    for (int iy = iy0; iy <= iy1; ++iy)
      for (int ix = ix0; ix <= ix1; ++ix) {
        const Vec2 p = position(ix, iy);
        float& d = obstacle_distance_[index(ix, iy)];
        d = std::min(d, static_cast<float>(o.footprint_distance(p.x, p.y)));
      }
  }
}

Vec2 TraversabilityMap::position(int ix, int iy) const {
  const Heightmap& h = terrain_->heightmap;
  return {h.x0 + ix * h.cell, h.y0 + iy * h.cell};
}

Vec2 TraversabilityMap::gradient_at(Vec2 p) const {
  const Bilinear b = locate(terrain_->heightmap, p);
  const Vec2 g00 = gradient(b.ix, b.iy), g10 = gradient(b.ix + 1, b.iy);
  const Vec2 g01 = gradient(b.ix, b.iy + 1), g11 = gradient(b.ix + 1, b.iy + 1);
  return (1 - b.fy) * ((1 - b.fx) * g00 + b.fx * g10) + b.fy * ((1 - b.fx) * g01 + b.fx * g11);
}

double TraversabilityMap::ditch_at(Vec2 p, bool with_clearance) const {
  const auto& m = with_clearance ? ditch_inflated_ : ditch_;
  const Bilinear b = locate(terrain_->heightmap, p);
  auto v = [&](int ix, int iy) { return static_cast<double>(m[index(ix, iy)]); };
  return (1 - b.fy) * ((1 - b.fx) * v(b.ix, b.iy) + b.fx * v(b.ix + 1, b.iy)) +
         b.fy * ((1 - b.fx) * v(b.ix, b.iy + 1) + b.fx * v(b.ix + 1, b.iy + 1));
}

bool TraversabilityMap::passable(int ix, int iy, double extra_clearance_m) const {
  const Heightmap& h = terrain_->heightmap;
  const Vec2 p = position(ix, iy);
  const double m = options_.edge_margin_m;
  if (p.x < h.x0 + m || p.x > h.x_max() - m || p.y < h.y0 + m || p.y > h.y_max() - m) return false;
  const size_t k = index(ix, iy);
  if (ditch_inflated_[k]) return false;
  if (obstacle_distance_[k] < options_.obstacle_clearance_m + extra_clearance_m) return false;
  return gradient_[k].norm() <= tan_any_;
}

bool TraversabilityMap::heading_ok(Vec2 g, Vec2 d) const {
  return heading_within(g, d, tan_grade_, tan_side_);
}

int TraversabilityMap::ditch_cell_count() const {
  return static_cast<int>(std::count(ditch_.begin(), ditch_.end(), 1));
}

bool path_is_feasible(const TraversabilityMap& map, const std::vector<Vec2>& path, std::string* why) {
  auto fail = [&](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  if (path.size() < 2) return fail("a path needs at least two points");
  const Terrain& terrain = map.terrain();
  const Heightmap& h = terrain.heightmap;
  const TraversabilityOptions& o = map.options();
  const double step = 0.25 * h.cell;
  for (size_t i = 1; i < path.size(); ++i) {
    const Vec2 a = path[i - 1], b = path[i];
    const double len = (b - a).norm();
    if (!std::isfinite(len)) return fail("point " + std::to_string(i) + " is not finite");
    if (len == 0.0) continue;
    const Vec2 d = (1.0 / len) * (b - a);
    const int n = std::max(1, static_cast<int>(std::ceil(len / step)));
    for (int k = (i == 1 ? 0 : 1); k <= n; ++k) {
      const Vec2 p = a + (len * k / n) * d;
      auto where = [&] {
        std::ostringstream os;
        os.precision(4);
        os << "at (" << p.x << ", " << p.y << ") on segment " << i - 1 << ": ";
        return os.str();
      };
      if (p.x < h.x0 + o.edge_margin_m || p.x > h.x_max() - o.edge_margin_m || p.y < h.y0 + o.edge_margin_m ||
          p.y > h.y_max() - o.edge_margin_m)
        return fail(where() + "closer than " + std::to_string(o.edge_margin_m) + " m to the map edge");
      // the grid distance at the nearest sample bounds the true one (distance is 1-Lipschitz), so the
      // exact distance to every obstacle is only needed close to one
      const int nx = std::clamp(static_cast<int>(std::lround((p.x - h.x0) / h.cell)), 0, map.nx() - 1);
      const int ny = std::clamp(static_cast<int>(std::lround((p.y - h.y0) / h.cell)), 0, map.ny() - 1);
      const bool surely_clear = map.obstacle_distance(nx, ny) - 0.7072 * h.cell >= o.obstacle_clearance_m;
      const double clearance = surely_clear ? o.obstacle_clearance_m : terrain.obstacle_distance(p.x, p.y);
      if (clearance < o.obstacle_clearance_m)
        return fail(where() + "obstacle clearance " + std::to_string(clearance) + " m < " +
                    std::to_string(o.obstacle_clearance_m) + " m");
      if (map.ditch_at(p, true) > 0.5) return fail(where() + "in or next to a ditch");
      const Vec2 g = map.gradient_at(p);
      if (!map.heading_ok(g, d)) {
        const double grade = std::atan(std::abs(g.dot(d))) * 180 / M_PI;
        const double side = std::atan(std::abs(g.cross(d))) * 180 / M_PI;
        return fail(where() + "grade " + std::to_string(grade) + " deg, side slope " + std::to_string(side) +
                    " deg exceed the limits");
      }
    }
  }
  return true;
}

bool path_is_feasible(const Terrain& terrain, const std::vector<Vec2>& path, const TraversabilityOptions& options,
                      std::string* why) {
  return path_is_feasible(TraversabilityMap(terrain, options), path, why);
}

}  // namespace offroad
