#include "planning/planning_model.h"

#include "planning/cost_to_go.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "offroad/error.h"
#include "terrain/traversability.h"

// The rollout loops are independent per sample; "omp simd" (-fopenmp-simd: the pragma only, no
// OpenMP runtime) makes GCC vectorise them, which its own analysis gives up on for loops this long.
#define OFFROAD_SIMD _Pragma("omp simd")

namespace offroad {

namespace {

constexpr float kGravity = 9.81f;

}  // namespace

// ---------------------------------------------------------------------------------------------------
// TerrainGrid

void TerrainGrid::build(const Terrain& terrain, double cell, double distance_cap, bool steep_obstacles) {
  const Heightmap& hm = terrain.heightmap;
  if (hm.nx < 2 || hm.ny < 2 || hm.z.size() != static_cast<size_t>(hm.nx) * hm.ny)
    throw InputError("planning grid: the terrain's heightmap is empty or inconsistent (" + std::to_string(hm.nx) +
                     " x " + std::to_string(hm.ny) + " samples, " + std::to_string(hm.z.size()) + " heights)");
  if (!(cell > 0)) throw InputError("planning grid: parameter \"grid_cell\" must be positive");
  cell_ = static_cast<float>(cell);
  inv_cell_ = 1.0f / cell_;
  distance_cap_ = static_cast<float>(distance_cap);
  x0_ = static_cast<float>(hm.x0);
  y0_ = static_cast<float>(hm.y0);
  nx_ = std::max(2, static_cast<int>(std::floor((hm.x_max() - hm.x0) / cell)) + 1);
  ny_ = std::max(2, static_cast<int>(std::floor((hm.y_max() - hm.y0) / cell)) + 1);
  x_max_ = x0_ + (nx_ - 1) * cell_;
  y_max_ = y0_ + (ny_ - 1) * cell_;

  std::vector<float> h(static_cast<size_t>(nx_) * ny_);
  for (int iy = 0; iy < ny_; ++iy)
    for (int ix = 0; ix < nx_; ++ix)
      h[static_cast<size_t>(iy) * nx_ + ix] = static_cast<float>(hm.height(x0_ + ix * cell, y0_ + iy * cell));

  // obstacle distances: each obstacle only touches the nodes within its extent plus the cap, so the
  // cost of the build grows with the obstacles' area, not with obstacles x map
  std::vector<float> distances(h.size(), distance_cap_);
  for (const Obstacle& o : terrain.obstacles) {
    double extent = o.size[0];
    if (o.shape == Obstacle::Shape::box) extent = std::hypot(o.size[0], o.size[1]);
    if (o.shape == Obstacle::Shape::cylinder) extent = std::hypot(o.size[0], o.size[1]);
    const double reach = extent + distance_cap;
    const int ix0 = std::max(0, static_cast<int>(std::floor((o.x - reach - x0_) / cell)));
    const int ix1 = std::min(nx_ - 1, static_cast<int>(std::ceil((o.x + reach - x0_) / cell)));
    const int iy0 = std::max(0, static_cast<int>(std::floor((o.y - reach - y0_) / cell)));
    const int iy1 = std::min(ny_ - 1, static_cast<int>(std::ceil((o.y + reach - y0_) / cell)));
    for (int iy = iy0; iy <= iy1; ++iy)
      for (int ix = ix0; ix <= ix1; ++ix) {
        float& d = distances[static_cast<size_t>(iy) * nx_ + ix];
        d = std::min(d, static_cast<float>(o.footprint_distance(x0_ + ix * cell, y0_ + iy * cell)));
      }
  }

  // ditches are impassable (docs/terrain.md): the distance channel also holds the distance to the
  // nearest ditch cell, as the route generator finds them (TraversabilityMap, default options), so the
  // footprint circles treat a ditch like an obstacle instead of only paying the weak vertical and
  // slope terms that a slow rollout into it hardly sees. With steep_obstacles the cells too steep for
  // any heading (the route generator's A* never enters them either) count alike: the slope term
  // alone (a squared excess grade) is cheaper than a detour to a planner heading for a goal beyond a
  // hill, and on such ground the vehicle stalls or rolls (docs/planners.md, "Failures on slopes")
  const TraversabilityMap traversability(terrain, TraversabilityOptions{});
  auto source = [&](int jx, int jy) {
    return traversability.is_ditch(jx, jy) || (steep_obstacles && traversability.is_too_steep(jx, jy));
  };
  // Exact, without visiting every node near every source sample: a node farther than half a sample
  // spacing (along x or y) from a source sample whose four neighbours are sources too is nearer to
  // that neighbour, so such interior samples only reach the nodes within half a spacing, and only
  // the region's boundary samples reach out to the cap (a hillside of steep cells is mostly interior)
  const int reach_nodes = static_cast<int>(std::ceil(distance_cap / cell));
  const int interior_reach = static_cast<int>(std::ceil(0.5 * hm.cell / cell)) + 1;  // +1: grids not aligned
  for (int jy = 0; jy < hm.ny; ++jy)
    for (int jx = 0; jx < hm.nx; ++jx) {
      if (!source(jx, jy)) continue;
      const bool interior = jx > 0 && jy > 0 && jx + 1 < hm.nx && jy + 1 < hm.ny && source(jx - 1, jy) &&
                            source(jx + 1, jy) && source(jx, jy - 1) && source(jx, jy + 1);
      const int reach = interior ? interior_reach : reach_nodes;
      const Vec2 p = traversability.position(jx, jy);
      const int cx = static_cast<int>(std::lround((p.x - x0_) / cell)), cy = static_cast<int>(std::lround((p.y - y0_) / cell));
      for (int iy = std::max(0, cy - reach); iy <= std::min(ny_ - 1, cy + reach); ++iy)
        for (int ix = std::max(0, cx - reach); ix <= std::min(nx_ - 1, cx + reach); ++ix) {
          float& d = distances[static_cast<size_t>(iy) * nx_ + ix];
          d = std::min(d, static_cast<float>(std::hypot(x0_ + ix * cell - p.x, y0_ + iy * cell - p.y)));
        }
    }

  // the four channels at every node, then each cell's bilinear coefficients from its four corners
  // (in double, so a cell whose corners agree gets exactly zero slopes: "beyond the cap" stays exact)
  std::vector<Eigen::Array4d> nodes(h.size());
  for (int iy = 0; iy < ny_; ++iy)
    for (int ix = 0; ix < nx_; ++ix) {
      const int xa = std::max(ix - 1, 0), xb = std::min(ix + 1, nx_ - 1);
      const int ya = std::max(iy - 1, 0), yb = std::min(iy + 1, ny_ - 1);
      const size_t i = static_cast<size_t>(iy) * nx_ + ix;
      const float gx = (h[static_cast<size_t>(iy) * nx_ + xb] - h[static_cast<size_t>(iy) * nx_ + xa]) / ((xb - xa) * cell_);
      const float gy = (h[static_cast<size_t>(yb) * nx_ + ix] - h[static_cast<size_t>(ya) * nx_ + ix]) / ((yb - ya) * cell_);
      nodes[i] = Eigen::Array4d(h[i], gx, gy, distances[i]);
    }
  const int cx = nx_ - 1;
  cells_.resize(static_cast<size_t>(cx) * (ny_ - 1));
  for (int iy = 0; iy + 1 < ny_; ++iy)
    for (int ix = 0; ix < cx; ++ix) {
      const size_t i = static_cast<size_t>(iy) * nx_ + ix;
      const Eigen::Array4d& n00 = nodes[i];
      const Eigen::Array4d& n10 = nodes[i + 1];
      const Eigen::Array4d& n01 = nodes[i + nx_];
      const Eigen::Array4d& n11 = nodes[i + nx_ + 1];
      Cell& c = cells_[static_cast<size_t>(iy) * cx + ix];
      Eigen::Map<Eigen::Array4f>(c.a) = n00.cast<float>();
      Eigen::Map<Eigen::Array4f>(c.b) = (n10 - n00).cast<float>();
      Eigen::Map<Eigen::Array4f>(c.c) = (n01 - n00).cast<float>();
      Eigen::Map<Eigen::Array4f>(c.d) = (n11 - n10 - n01 + n00).cast<float>();
    }
}

namespace {

// The cell under grid coordinates and the fractions across it; the clamp makes points off the grid
// read its edge.
struct CellRef {
  int index;
  float fx, fy;
};
inline CellRef locate(float x, float y, float x0, float y0, float inv_cell, float gx_max, float gy_max, int cells_x) {
  float gx = std::min(std::max((x - x0) * inv_cell, 0.0f), gx_max);
  float gy = std::min(std::max((y - y0) * inv_cell, 0.0f), gy_max);
  const int ix = static_cast<int>(gx), iy = static_cast<int>(gy);
  return {iy * cells_x + ix, gx - ix, gy - iy};
}

inline Eigen::Array4f bilinear(const TerrainGrid::Cell& c, float fx, float fy) {
  using Row = Eigen::Map<const Eigen::Array4f, Eigen::Aligned16>;
  return (Row(c.a) + fx * Row(c.b)) + fy * (Row(c.c) + fx * Row(c.d));
}

inline float bilinear_distance(const TerrainGrid::Cell& c, float fx, float fy) {
  constexpr int k = TerrainGrid::kDistance;
  return (c.a[k] + fx * c.b[k]) + fy * (c.c[k] + fx * c.d[k]);
}

}  // namespace

TerrainGrid::Sample TerrainGrid::at(double x, double y) const {
  const CellRef r = locate(static_cast<float>(x), static_cast<float>(y), x0_, y0_, inv_cell_, nx_ - 1.001f,
                           ny_ - 1.001f, nx_ - 1);
  const Eigen::Array4f v = bilinear(cells_[r.index], r.fx, r.fy);
  return {v[kHeight], v[kGradX], v[kGradY], v[kDistance]};
}

float TerrainGrid::distance_at(float x, float y) const {
  const CellRef r = locate(x, y, x0_, y0_, inv_cell_, nx_ - 1.001f, ny_ - 1.001f, nx_ - 1);
  return bilinear_distance(cells_[r.index], r.fx, r.fy);
}

// ---------------------------------------------------------------------------------------------------
// ModelConfig

void ModelConfig::declare(Parameters& p, double default_dt, double default_target_speed) {
  const double inf = std::numeric_limits<double>::infinity();
  const ModelConfig d;
  const CostWeights& w = d.weights;
  p.number("dt", default_dt, 0.01, 5.0, "planning model time step, seconds")
      .number("target_speed", default_target_speed, 0.5, 40.0, "desired speed, m/s")
      .number("max_grade_deg", d.max_grade_deg, 1.0, 60.0, "grades along the heading beyond this are penalised")
      .number("max_lateral_accel", d.max_lateral_acceleration, 0.5, 20.0,
              "tyre grip: the model's path curvature is capped at this / v^2, m/s^2")
      .number("rollover_limit_ratio", d.rollover_limit_ratio, 0.05, 2.0,
              "tip ratio (lateral over tip-limit acceleration) beyond which the rollover limit term applies")
      .number("body_half_width", d.body_half_width, 0.1, 5.0, "vehicle half width for the obstacle footprint, m")
      .number("body_half_length", d.body_half_length, 0.1, 10.0, "vehicle half length for the obstacle footprint, m")
      .number("obstacle_margin", d.obstacle_margin, 0.0, 5.0, "clearance added to the footprint, m")
      .number("obstacle_inflation", d.obstacle_inflation, 0.05, 20.0,
              "clearance over which the obstacle cost ramps down to zero, m")
      .number("cost_progress", w.progress, 0, inf, "weight: distance to the target point, per second")
      .number("cost_terminal", w.terminal, 0, inf, "weight: distance to the target point at the horizon's end")
      .number("cost_path", w.path, 0, inf, "weight: lateral offset from the guidance line, per second")
      .number("cost_speed", w.speed, 0, inf, "weight: squared speed error, per second")
      .number("cost_rollover", w.rollover, 0, inf, "weight: squared tip ratio, per second")
      .number("cost_rollover_limit", w.rollover_limit, 0, inf, "weight: tip ratio beyond the limit, per second")
      .number("cost_vertical", w.vertical, 0, inf, "weight: squared vertical acceleration (ditches), per second")
      .number("cost_slope", w.slope, 0, inf, "weight: squared grade beyond the maximum, per second")
      .number("cost_obstacle", w.obstacle, 0, inf, "weight: obstacle proximity within the inflation, per second")
      .number("cost_collision", w.collision, 0, inf, "weight: footprint overlapping an obstacle or off the map")
      .number("cost_effort", w.effort, 0, inf, "weight: squared commands, per second")
      .number("cost_smoothness", w.smoothness, 0, inf, "weight: squared command changes, per step");
}

ModelConfig ModelConfig::from(const Parameters& p, const VehicleInfo& vehicle) {
  ModelConfig c;
  c.vehicle = vehicle;
  c.dt = p.get_number("dt");
  c.target_speed = p.get_number("target_speed");
  c.max_grade_deg = p.get_number("max_grade_deg");
  c.max_lateral_acceleration = p.get_number("max_lateral_accel");
  c.rollover_limit_ratio = p.get_number("rollover_limit_ratio");
  c.body_half_width = p.get_number("body_half_width");
  c.body_half_length = p.get_number("body_half_length");
  c.obstacle_margin = p.get_number("obstacle_margin");
  c.obstacle_inflation = p.get_number("obstacle_inflation");
  CostWeights& w = c.weights;
  w.progress = p.get_number("cost_progress");
  w.terminal = p.get_number("cost_terminal");
  w.path = p.get_number("cost_path");
  w.speed = p.get_number("cost_speed");
  w.rollover = p.get_number("cost_rollover");
  w.rollover_limit = p.get_number("cost_rollover_limit");
  w.vertical = p.get_number("cost_vertical");
  w.slope = p.get_number("cost_slope");
  w.obstacle = p.get_number("cost_obstacle");
  w.collision = p.get_number("cost_collision");
  w.effort = p.get_number("cost_effort");
  w.smoothness = p.get_number("cost_smoothness");
  return c;
}

// ---------------------------------------------------------------------------------------------------
// RolloutBatch

namespace {
enum Term { kProgress, kTerminal, kPath, kSpeed, kRollover, kVertical, kSlope, kObstacle, kEffort, kSmoothness, kTerms };
}

void RolloutBatch::start(const PlanningModel& model, const ModelState& s0, const RolloutTarget& target, int count,
                         bool record_terms) {
  model_ = &model;
  count_ = count;
  record_ = record_terms;
  const ModelConfig& c = model.config();
  const VehicleInfo& veh = c.vehicle;
  dt_ = static_cast<float>(c.dt);
  steer_step_ = static_cast<float>(veh.steer_rate * c.dt);
  max_steer_ = static_cast<float>(veh.max_steer_angle);
  inv_wheelbase_ = static_cast<float>(1.0 / veh.wheelbase);
  amax_ = static_cast<float>(veh.max_acceleration);
  dmax_ = static_cast<float>(veh.max_deceleration);
  vmax_ = static_cast<float>(veh.max_speed);
  alat_ = static_cast<float>(c.max_lateral_acceleration);
  inv_taper_ = static_cast<float>(1.0 / (c.drive_taper_fraction * veh.max_speed));
  // static tip-over limit of a rigid vehicle: lateral acceleration g * (track / 2) / cg height
  tip_ = static_cast<float>(kGravity * veh.track / (2.0 * veh.cg_height));
  tx_ = static_cast<float>(target.target.x);
  ty_ = static_cast<float>(target.target.y);
  lx_ = static_cast<float>(target.line_origin.x);
  ly_ = static_cast<float>(target.line_origin.y);
  ldx_ = static_cast<float>(target.line_direction.x);
  ldy_ = static_cast<float>(target.line_direction.y);
  vt_ = static_cast<float>(target.target_speed);
  cost_to_go_ = target.cost_to_go.get();
  max_grade_ = static_cast<float>(std::tan(c.max_grade_deg * M_PI / 180.0));
  roll_limit_ = static_cast<float>(c.rollover_limit_ratio);
  radius_ = static_cast<float>(c.body_half_width + c.obstacle_margin);
  circle_offset_ = static_cast<float>(std::max(0.0, c.body_half_length - c.body_half_width));
  inv_inflation_ = static_cast<float>(1.0 / c.obstacle_inflation);

  for (Eigen::ArrayXf* a : {&x_, &y_, &c_, &s_, &v_, &st_, &grade_, &prev_steer_, &prev_throttle_, &cost_, &gx_, &gy_,
                            &d_centre_, &d_front_, &d_rear_, &kappa_, &to_go_, &fx_centre_, &fy_centre_, &fx_front_,
                            &fy_front_, &fx_rear_, &fy_rear_})
    if (a->size() != count) a->resize(count);
  for (Eigen::ArrayXi* a : {&cell_centre_, &cell_front_, &cell_rear_})
    if (a->size() != count) a->resize(count);
  x_.setConstant(static_cast<float>(s0.x));
  y_.setConstant(static_cast<float>(s0.y));
  c_.setConstant(static_cast<float>(std::cos(s0.yaw)));
  s_.setConstant(static_cast<float>(std::sin(s0.yaw)));
  v_.setConstant(static_cast<float>(std::clamp(s0.speed, 0.0, veh.max_speed)));
  st_.setConstant(static_cast<float>(std::clamp(s0.steer, -1.0, 1.0)));
  prev_steer_ = st_;
  prev_throttle_.setConstant(static_cast<float>(std::clamp(s0.throttle, -1.0, 1.0)));
  cost_.setZero();
  look_up_terrain();
  grade_ = gx_ * c_ + gy_ * s_;
  if (record_) {
    terms_.resize(kTerms, count);
    terms_.setZero();
  }
}

void RolloutBatch::look_up_terrain() {
  const TerrainGrid& g = model_->grid();
  const int n = count_, cells_x = g.nx() - 1;
  const float x0 = g.x0(), y0 = g.y0(), inv = 1.0f / g.cell();
  const float gx_max = g.nx() - 1.001f, gy_max = g.ny() - 1.001f;
  const float off = circle_offset_;
  const float* __restrict px = x_.data();
  const float* __restrict py = y_.data();
  const float* __restrict pc = c_.data();
  const float* __restrict ps = s_.data();
  int* __restrict ic = cell_centre_.data();
  int* __restrict i_f = cell_front_.data();
  int* __restrict ir = cell_rear_.data();
  float* __restrict fxc = fx_centre_.data();
  float* __restrict fyc = fy_centre_.data();
  float* __restrict fxf = fx_front_.data();
  float* __restrict fyf = fy_front_.data();
  float* __restrict fxr = fx_rear_.data();
  float* __restrict fyr = fy_rear_.data();
  // where: grid arithmetic for all samples, vectorised (the clamp makes points off the grid read its
  // edge, so the indices need no bounds checks)
OFFROAD_SIMD
  for (int k = 0; k < n; ++k) {
    const CellRef c = locate(px[k], py[k], x0, y0, inv, gx_max, gy_max, cells_x);
    const CellRef f = locate(px[k] + off * pc[k], py[k] + off * ps[k], x0, y0, inv, gx_max, gy_max, cells_x);
    const CellRef r = locate(px[k] + -off * pc[k], py[k] + -off * ps[k], x0, y0, inv, gx_max, gy_max, cells_x);
    ic[k] = c.index;
    fxc[k] = c.fx;
    fyc[k] = c.fy;
    i_f[k] = f.index;
    fxf[k] = f.fx;
    fyf[k] = f.fy;
    ir[k] = r.index;
    fxr[k] = r.fx;
    fyr[k] = r.fy;
  }
  // what: one cache line per point (the centre's gradient and distance in one 4-wide evaluation)
  const TerrainGrid::Cell* cells = g.cells();
  float* __restrict gx = gx_.data();
  float* __restrict gy = gy_.data();
  float* __restrict dc = d_centre_.data();
  float* __restrict df = d_front_.data();
  float* __restrict dr = d_rear_.data();
  for (int k = 0; k < n; ++k) {
    const Eigen::Array4f v = bilinear(cells[ic[k]], fxc[k], fyc[k]);
    gx[k] = v[TerrainGrid::kGradX];
    gy[k] = v[TerrainGrid::kGradY];
    dc[k] = v[TerrainGrid::kDistance];
    df[k] = bilinear_distance(cells[i_f[k]], fxf[k], fyf[k]);
    dr[k] = bilinear_distance(cells[ir[k]], fxr[k], fyr[k]);
  }
}

void RolloutBatch::step(const float* steer_p, const float* throttle_p) {
  const int n = count_;
  const float dt = dt_, steer_step = steer_step_, amax = amax_, dmax = dmax_, vmax = vmax_, inv_taper = inv_taper_;
  const float max_steer = max_steer_, inv_wheelbase = inv_wheelbase_, alat = alat_;
  const float* __restrict u_s = steer_p;
  const float* __restrict u_t = throttle_p;
  float* __restrict x = x_.data();
  float* __restrict y = y_.data();
  float* __restrict c = c_.data();
  float* __restrict s = s_.data();
  float* __restrict v = v_.data();
  float* __restrict st = st_.data();
  float* __restrict kappa = kappa_.data();
  const float* __restrict grade = grade_.data();
OFFROAD_SIMD
  for (int k = 0; k < n; ++k) {
    // steering follows the command at a limited rate; the acceleration is the throttle's (asymmetric
    // drive and brake limits; the drive torque tapers to zero at top speed, as the MuJoCo vehicle's
    // does) minus gravity along the heading
    const float steer = st[k] + std::max(std::min(u_s[k] - st[k], steer_step), -steer_step);
    st[k] = steer;
    const float ut = u_t[k], g = grade[k];
    const float taper = std::min(std::max((vmax - v[k]) * inv_taper, 0.0f), 1.0f);
    const float drive = ut * amax * taper, brake = ut * dmax;
    const float accel = (ut > 0.0f ? drive : brake) - kGravity * g * (1.0f / std::sqrt(1.0f + g * g));
    const float speed = std::min(std::max(v[k] + accel * dt, 0.0f), vmax);
    v[k] = speed;
    // curvature of the bicycle (tan by its [5/4] Pade approximant: |angle| <= max steer < 1.2 rad,
    // relative error < 1e-6 at 0.6 rad, < 1e-4 at 1.2, and no vectorised tan in the library)
    const float a = steer * max_steer, a2 = a * a;
    const float kap = a * (945.0f - a2 * (105.0f - a2)) / (945.0f - a2 * (420.0f - 15.0f * a2)) * inv_wheelbase;
    kappa[k] = kap;   // commanded: the rollover term's
    const float ck = c[k], sk = s[k];
    x[k] += speed * ck * dt;
    y[k] += speed * sk * dt;
    // the tyres cannot give more than alat of lateral acceleration: at speed the real vehicle
    // understeers, so the path's curvature is capped at alat / v^2 (model-vs-MuJoCo test); the
    // heading turns by the small angle v kappa dt, rotated by polynomials instead of trig calls
    const float cap = alat / (speed * speed + 1e-3f);
    const float turn = speed * std::max(std::min(kap, cap), -cap) * dt;
    const float d2 = turn * turn;
    const float cd = 1.0f - d2 * (0.5f - d2 * (1.0f / 24.0f));
    const float sd = turn * (1.0f - d2 * ((1.0f / 6.0f) - d2 * (1.0f / 120.0f)));
    float cn = ck * cd - sk * sd, sn = sk * cd + ck * sd;
    // one Newton step back onto the unit circle keeps the drift at float round-off
    const float norm = 1.5f - 0.5f * (cn * cn + sn * sn);
    c[k] = cn * norm;
    s[k] = sn * norm;
  }
  look_up_terrain();
  if (record_)
    step_costs<true>(steer_p, throttle_p);
  else
    step_costs<false>(steer_p, throttle_p);
}

template <bool kRecord>
void RolloutBatch::step_costs(const float* steer_p, const float* throttle_p) {
  const int n = count_;
  const CostWeights& w = model_->config().weights;
  const TerrainGrid& g = model_->grid();
  const float dt = dt_, inv_dt = 1.0f / dt_, inv_tip = 1.0f / tip_, lx = lx_, ly = ly_, ldx = ldx_,
              ldy = ldy_, vt = vt_, roll_limit = roll_limit_, max_grade = max_grade_, radius = radius_,
              inv_inflation = inv_inflation_;
  const float x_lo = g.x0(), x_hi = g.x_max(), y_lo = g.y0(), y_hi = g.y_max();
  const float w_progress = static_cast<float>(w.progress), w_path = static_cast<float>(w.path),
              w_speed = static_cast<float>(w.speed), w_roll = static_cast<float>(w.rollover),
              w_roll_limit = static_cast<float>(w.rollover_limit), w_vertical = static_cast<float>(w.vertical),
              w_slope = static_cast<float>(w.slope), w_obstacle = static_cast<float>(w.obstacle),
              w_collision = static_cast<float>(w.collision), w_effort = static_cast<float>(w.effort),
              w_smooth = static_cast<float>(w.smoothness);
  const float w_path_line = cost_to_go_ ? 0.0f : w_path;
  distances_to_go();
  const float* __restrict to_go = to_go_.data();
  const float* __restrict u_s = steer_p;
  const float* __restrict u_t = throttle_p;
  const float* __restrict x = x_.data();
  const float* __restrict y = y_.data();
  const float* __restrict c = c_.data();
  const float* __restrict s = s_.data();
  const float* __restrict v = v_.data();
  const float* __restrict kappa = kappa_.data();
  const float* __restrict gx = gx_.data();
  const float* __restrict gy = gy_.data();
  const float* __restrict dc = d_centre_.data();
  const float* __restrict df = d_front_.data();
  const float* __restrict dr = d_rear_.data();
  float* __restrict grade = grade_.data();
  float* __restrict prev_s = prev_steer_.data();
  float* __restrict prev_t = prev_throttle_.data();
  float* __restrict cost = cost_.data();
  float* __restrict terms = kRecord ? terms_.data() : nullptr;
OFFROAD_SIMD
  for (int k = 0; k < n; ++k) {
    float total = cost[k];
    auto add = [&](int term, float weight, float value) {
      total += weight * value;
      if constexpr (kRecord) terms[static_cast<size_t>(k) * kTerms + term] += weight * value;
    };
    const float xk = x[k], yk = y[k], ck = c[k], sk = s[k], vk = v[k];
    // progress: distance to the target point (or the way left, with a cost-to-go field); path: lateral
    // offset from the guidance line
    add(kProgress, w_progress, to_go[k] * dt);
    add(kPath, w_path_line, std::abs(ldx * (yk - ly) - ldy * (xk - lx)) * dt);
    add(kSpeed, w_speed, (vk - vt) * (vk - vt) * dt);
    // rollover (Han et al. 2024): lateral acceleration v^2 kappa plus gravity along the side slope,
    // against the tip limit; the left-up side slope and a left turn both load the right wheels
    const float side = gy[k] * ck - gx[k] * sk;
    const float ratio = std::abs(vk * vk * kappa[k] + kGravity * side * (1.0f / std::sqrt(1.0f + side * side))) * inv_tip;
    add(kRollover, w_roll, ratio * ratio * dt);
    add(kRollover, w_roll_limit, ratio > roll_limit ? dt : 0.0f);
    // ditches: vertical acceleration = v^2 * d(grade)/ds = v * d(grade)/dt along the rollout
    const float new_grade = gx[k] * ck + gy[k] * sk;
    const float vertical = vk * (new_grade - grade[k]) * inv_dt;
    add(kVertical, w_vertical, vertical * vertical * dt);
    grade[k] = new_grade;
    const float steep = std::max(std::abs(new_grade) - max_grade, 0.0f);
    add(kSlope, w_slope, steep * steep * dt);
    // obstacles: three footprint circles; collision inside, a quadratic ramp over the inflation band;
    // leaving the map counts as a collision
    const bool off_map = (xk < x_lo) | (xk > x_hi) | (yk < y_lo) | (yk > y_hi);
    auto circle = [&](float d) {
      const float ramp = std::max(1.0f - (d - radius) * inv_inflation, 0.0f);
      return d < radius ? w_collision : w_obstacle * (ramp * ramp);
    };
    float obstacle = off_map ? w_collision : 0.0f;
    obstacle += circle(dc[k]);
    obstacle += circle(df[k]);
    obstacle += circle(dr[k]);
    add(kObstacle, 1.0f, obstacle * dt);
    const float us = u_s[k], ut = u_t[k];
    add(kEffort, w_effort, (us * us + ut * ut) * dt);
    add(kSmoothness, w_smooth, (us - prev_s[k]) * (us - prev_s[k]) + (ut - prev_t[k]) * (ut - prev_t[k]));
    prev_s[k] = us;
    prev_t[k] = ut;
    cost[k] = total;
  }
}

void RolloutBatch::distances_to_go() {
  const float tx = tx_, ty = ty_;
  const float* __restrict x = x_.data();
  const float* __restrict y = y_.data();
  float* __restrict out = to_go_.data();
  if (cost_to_go_) {
    for (int k = 0; k < count_; ++k) out[k] = cost_to_go_->at(x[k], y[k]);
    return;
  }
OFFROAD_SIMD
  for (int k = 0; k < count_; ++k) out[k] = std::sqrt((x[k] - tx) * (x[k] - tx) + (y[k] - ty) * (y[k] - ty));
}

void RolloutBatch::finish() {
  const float wt = static_cast<float>(model_->config().weights.terminal);
  distances_to_go();
  const float* __restrict to_go = to_go_.data();
  float* __restrict cost = cost_.data();
OFFROAD_SIMD
  for (int k = 0; k < count_; ++k) cost[k] += wt * to_go[k];
  if (record_)
    for (int k = 0; k < count_; ++k) terms_(kTerminal, k) += wt * to_go[k];
}

ModelState RolloutBatch::state(int k) const {
  ModelState s;
  s.x = x_[k];
  s.y = y_[k];
  s.yaw = std::atan2(s_[k], c_[k]);
  s.speed = v_[k];
  s.steer = st_[k];
  s.throttle = prev_throttle_[k];
  return s;
}

CostBreakdown RolloutBatch::terms(int k) const {
  CostBreakdown b;
  if (!record_) return b;
  b.progress = terms_(kProgress, k);
  b.terminal = terms_(kTerminal, k);
  b.path = terms_(kPath, k);
  b.speed = terms_(kSpeed, k);
  b.rollover = terms_(kRollover, k);
  b.vertical = terms_(kVertical, k);
  b.slope = terms_(kSlope, k);
  b.obstacle = terms_(kObstacle, k);
  b.effort = terms_(kEffort, k);
  b.smoothness = terms_(kSmoothness, k);
  return b;
}

// ---------------------------------------------------------------------------------------------------
// PlanningModel

PlanningModel::PlanningModel(const ModelConfig& config, std::shared_ptr<const TerrainGrid> grid)
    : config_(config), grid_(std::move(grid)) {
  OFFROAD_CHECK(grid_ != nullptr, "planning model without a terrain grid");
}

Rollout PlanningModel::simulate(const ModelState& start, const RolloutTarget& target,
                                const std::vector<Action>& controls) const {
  RolloutBatch batch;
  batch.start(*this, start, target, 1, true);
  Rollout out;
  out.states.reserve(controls.size() + 1);
  out.states.push_back(start);
  for (const Action& a : controls) {
    const float s = static_cast<float>(std::clamp(a.steer, -1.0, 1.0));
    const float t = static_cast<float>(std::clamp(a.throttle, -1.0, 1.0));
    batch.step(&s, &t);
    out.states.push_back(batch.state(0));
  }
  batch.finish();
  out.cost = batch.terms(0);
  return out;
}

void PlanningModel::attitude(double x, double y, double yaw, double* roll, double* pitch, double* height) const {
  const TerrainGrid::Sample s = grid_->at(x, y);
  const double c = std::cos(yaw), sn = std::sin(yaw);
  if (roll) *roll = std::atan(-s.grad_x * sn + s.grad_y * c);
  // uphill ahead raises the nose: pitch (positive nose-down) is minus the grade
  if (pitch) *pitch = -std::atan(s.grad_x * c + s.grad_y * sn);
  if (height) *height = s.height;
}

ModelState model_state_from(const Observation& observation, const VehicleInfo& vehicle) {
  const VehicleState& v = observation.state;
  ModelState s;
  s.x = v.pose.x;
  s.y = v.pose.y;
  s.yaw = v.pose.yaw;
  s.speed = std::max(0.0, v.speed);
  s.steer = std::clamp(v.steer_angle / vehicle.max_steer_angle, -1.0, 1.0);
  s.throttle = std::clamp(observation.previous_action.throttle, -1.0, 1.0);
  return s;
}

}  // namespace offroad
