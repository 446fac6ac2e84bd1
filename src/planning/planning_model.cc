#include "planning/planning_model.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "offroad/error.h"

namespace offroad {

namespace {

constexpr float kGravity = 9.81f;

// tan on [-1.2, 1.2] rad by its [5/4] Pade approximant (relative error < 1e-6 at 0.6 rad, < 1e-4 at
// 1.2), because Eigen has no vectorised tan and steering angles stay in that range.
template <typename Derived>
auto pade_tan(const Eigen::ArrayBase<Derived>& x) {
  const auto x2 = x.square();
  return x * (945.0f - x2 * (105.0f - x2)) / (945.0f - x2 * (420.0f - 15.0f * x2));
}

}  // namespace

// ---------------------------------------------------------------------------------------------------
// TerrainGrid

void TerrainGrid::build(const Terrain& terrain, double cell, double distance_cap) {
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
  distances_.assign(h.size(), distance_cap_);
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
        float& d = distances_[static_cast<size_t>(iy) * nx_ + ix];
        d = std::min(d, static_cast<float>(o.footprint_distance(x0_ + ix * cell, y0_ + iy * cell)));
      }
  }

  nodes_.resize(h.size());
  for (int iy = 0; iy < ny_; ++iy)
    for (int ix = 0; ix < nx_; ++ix) {
      const int xa = std::max(ix - 1, 0), xb = std::min(ix + 1, nx_ - 1);
      const int ya = std::max(iy - 1, 0), yb = std::min(iy + 1, ny_ - 1);
      const size_t i = static_cast<size_t>(iy) * nx_ + ix;
      const float gx = (h[static_cast<size_t>(iy) * nx_ + xb] - h[static_cast<size_t>(iy) * nx_ + xa]) / ((xb - xa) * cell_);
      const float gy = (h[static_cast<size_t>(yb) * nx_ + ix] - h[static_cast<size_t>(ya) * nx_ + ix]) / ((yb - ya) * cell_);
      nodes_[i] = Eigen::Array4f(h[i], gx, gy, distances_[i]);
    }
}

TerrainGrid::Sample TerrainGrid::at(double x, double y) const {
  const float gx = std::clamp((static_cast<float>(x) - x0_) * inv_cell_, 0.0f, nx_ - 1.001f);
  const float gy = std::clamp((static_cast<float>(y) - y0_) * inv_cell_, 0.0f, ny_ - 1.001f);
  const int ix = static_cast<int>(gx), iy = static_cast<int>(gy);
  const float fx = gx - ix, fy = gy - iy;
  const size_t i = static_cast<size_t>(iy) * nx_ + ix;
  const Eigen::Array4f a = (1 - fx) * nodes_[i] + fx * nodes_[i + 1];
  const Eigen::Array4f b = (1 - fx) * nodes_[i + nx_] + fx * nodes_[i + nx_ + 1];
  const Eigen::Array4f r = (1 - fy) * a + fy * b;
  return {r[0], r[1], r[2], r[3]};
}

float TerrainGrid::distance_at(float x, float y) const {
  const float gx = std::clamp((x - x0_) * inv_cell_, 0.0f, nx_ - 1.001f);
  const float gy = std::clamp((y - y0_) * inv_cell_, 0.0f, ny_ - 1.001f);
  const int ix = static_cast<int>(gx), iy = static_cast<int>(gy);
  const float fx = gx - ix, fy = gy - iy;
  const float* d = distances_.data() + static_cast<size_t>(iy) * nx_ + ix;
  return (1 - fy) * ((1 - fx) * d[0] + fx * d[1]) + fy * ((1 - fx) * d[nx_] + fx * d[nx_ + 1]);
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
  max_grade_ = static_cast<float>(std::tan(c.max_grade_deg * M_PI / 180.0));
  roll_limit_ = static_cast<float>(c.rollover_limit_ratio);
  radius_ = static_cast<float>(c.body_half_width + c.obstacle_margin);
  circle_offset_ = static_cast<float>(std::max(0.0, c.body_half_length - c.body_half_width));
  inv_inflation_ = static_cast<float>(1.0 / c.obstacle_inflation);

  for (Eigen::ArrayXf* a : {&x_, &y_, &c_, &s_, &v_, &st_, &grade_, &prev_steer_, &prev_throttle_, &cost_, &gx_, &gy_,
                            &d_centre_, &d_front_, &d_rear_, &tmp_a_, &tmp_b_, &tmp_c_})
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
  const float* nodes = g.nodes();
  const float* dist = g.distances();
  const int nx = g.nx();
  const float x0 = g.x0(), y0 = g.y0(), inv = 1.0f / g.cell();
  const float gxmax = g.nx() - 1.001f, gymax = g.ny() - 1.001f;
  const float off = circle_offset_;
  const float* px = x_.data();
  const float* py = y_.data();
  const float* pc = c_.data();
  const float* ps = s_.data();
  for (int k = 0; k < count_; ++k) {
    // centre: height gradient and obstacle distance in one four-channel bilinear lookup
    float fx = std::clamp((px[k] - x0) * inv, 0.0f, gxmax);
    float fy = std::clamp((py[k] - y0) * inv, 0.0f, gymax);
    int ix = static_cast<int>(fx), iy = static_cast<int>(fy);
    fx -= ix;
    fy -= iy;
    size_t i = static_cast<size_t>(iy) * nx + ix;
    using Node = Eigen::Map<const Eigen::Array4f, Eigen::Aligned16>;
    const Eigen::Array4f a = (1 - fx) * Node(nodes + 4 * i) + fx * Node(nodes + 4 * (i + 1));
    const Eigen::Array4f b = (1 - fx) * Node(nodes + 4 * (i + nx)) + fx * Node(nodes + 4 * (i + nx + 1));
    const Eigen::Array4f r = a + fy * (b - a);
    gx_[k] = r[1];
    gy_[k] = r[2];
    d_centre_[k] = r[3];
    // front and rear footprint circles: distance only
    for (int side = 0; side < 2; ++side) {
      const float o = side == 0 ? off : -off;
      float qx = std::clamp((px[k] + o * pc[k] - x0) * inv, 0.0f, gxmax);
      float qy = std::clamp((py[k] + o * ps[k] - y0) * inv, 0.0f, gymax);
      const int jx = static_cast<int>(qx), jy = static_cast<int>(qy);
      qx -= jx;
      qy -= jy;
      const float* d = dist + static_cast<size_t>(jy) * nx + jx;
      const float lo = d[0] + qx * (d[1] - d[0]);
      const float hi = d[nx] + qx * (d[nx + 1] - d[nx]);
      (side == 0 ? d_front_ : d_rear_)[k] = lo + qy * (hi - lo);
    }
  }
}

void RolloutBatch::step(const float* steer_p, const float* throttle_p) {
  const int n = count_;
  const Eigen::Map<const Eigen::ArrayXf> u_s(steer_p, n), u_t(throttle_p, n);
  const CostWeights& w = model_->config().weights;
  const float dt = dt_;

  // steering follows the command at a limited rate; the acceleration is the throttle's (asymmetric
  // drive and brake limits; the drive torque tapers to zero at top speed, as the MuJoCo vehicle's
  // does) minus gravity along the heading
  st_ += (u_s - st_).min(steer_step_).max(-steer_step_);
  tmp_a_ = (u_t > 0.0f).select(u_t * amax_ * ((vmax_ - v_) * inv_taper_).max(0.0f).min(1.0f), u_t * dmax_) -
           kGravity * grade_ * (1.0f + grade_.square()).rsqrt();
  v_ = (v_ + tmp_a_ * dt).max(0.0f).min(vmax_);
  // curvature of the bicycle, heading rotated by the small angle v * kappa * dt without trig calls
  tmp_b_ = pade_tan(st_ * max_steer_) * inv_wheelbase_;   // commanded kappa (the rollover term's)
  x_ += v_ * c_ * dt;
  y_ += v_ * s_ * dt;
  // the tyres cannot give more than alat of lateral acceleration: at speed the real vehicle
  // understeers, so the path's curvature is capped at alat / v^2 (model-vs-MuJoCo test)
  tmp_c_ = alat_ / (v_.square() + 1e-3f);
  tmp_c_ = v_ * tmp_b_.max(-tmp_c_).min(tmp_c_) * dt;       // heading change
  {
    const auto d2 = tmp_c_.square();
    const auto cd = 1.0f - d2 * (0.5f - d2 * (1.0f / 24.0f));
    const auto sd = tmp_c_ * (1.0f - d2 * ((1.0f / 6.0f) - d2 * (1.0f / 120.0f)));
    tmp_a_ = c_ * cd - s_ * sd;
    s_ = s_ * cd + c_ * sd;
    c_ = tmp_a_;
    // one Newton step back onto the unit circle keeps the drift at float round-off
    tmp_a_ = 1.5f - 0.5f * (c_.square() + s_.square());
    c_ *= tmp_a_;
    s_ *= tmp_a_;
  }
  look_up_terrain();

  // terms; each is computed into tmp_a_ and added to the total (and to the breakdown if recording)
  auto add = [&](int term, float weight) {
    cost_ += weight * tmp_a_;
    if (record_) terms_.row(term) += weight * tmp_a_.transpose();
  };
  // progress: distance to the target point
  tmp_a_ = ((x_ - tx_).square() + (y_ - ty_).square()).sqrt() * dt;
  add(kProgress, static_cast<float>(w.progress));
  // lateral offset from the guidance line
  tmp_a_ = (ldx_ * (y_ - ly_) - ldy_ * (x_ - lx_)).abs() * dt;
  add(kPath, static_cast<float>(w.path));
  tmp_a_ = (v_ - vt_).square() * dt;
  add(kSpeed, static_cast<float>(w.speed));
  // rollover (Han et al. 2024): lateral acceleration v^2 kappa plus gravity along the side slope,
  // against the tip limit; the left-up side slope and a left turn both load the right wheels
  {
    const auto side = gy_ * c_ - gx_ * s_;
    tmp_c_ = (v_.square() * tmp_b_ + kGravity * side * (1.0f + side.square()).rsqrt()).abs() * (1.0f / tip_);
    tmp_a_ = tmp_c_.square() * dt;
    add(kRollover, static_cast<float>(w.rollover));
    tmp_a_ = (tmp_c_ > roll_limit_).cast<float>() * dt;
    add(kRollover, static_cast<float>(w.rollover_limit));
  }
  // ditches: vertical acceleration = v^2 * d(grade)/ds = v * d(grade)/dt along the rollout
  tmp_b_ = gx_ * c_ + gy_ * s_;   // new grade along the heading
  tmp_a_ = (v_ * (tmp_b_ - grade_) * (1.0f / dt)).square() * dt;
  add(kVertical, static_cast<float>(w.vertical));
  grade_ = tmp_b_;
  tmp_a_ = (grade_.abs() - max_grade_).max(0.0f).square() * dt;
  add(kSlope, static_cast<float>(w.slope));
  // obstacles: three footprint circles; collision inside, a quadratic ramp over the inflation band;
  // leaving the map counts as a collision
  {
    const float wc = static_cast<float>(w.collision), wo = static_cast<float>(w.obstacle);
    const TerrainGrid& g = model_->grid();
    tmp_a_ = ((x_ < g.x0()) || (x_ > g.x_max()) || (y_ < g.y0()) || (y_ > g.y_max())).cast<float>() * wc;
    for (const Eigen::ArrayXf* d : {&d_centre_, &d_front_, &d_rear_})
      tmp_a_ += (*d < radius_).select(wc, wo * (1.0f - (*d - radius_) * inv_inflation_).max(0.0f).square());
    tmp_a_ *= dt;
    add(kObstacle, 1.0f);
  }
  tmp_a_ = (u_s.square() + u_t.square()) * dt;
  add(kEffort, static_cast<float>(w.effort));
  tmp_a_ = (u_s - prev_steer_).square() + (u_t - prev_throttle_).square();
  add(kSmoothness, static_cast<float>(w.smoothness));
  prev_steer_ = u_s;
  prev_throttle_ = u_t;
}

void RolloutBatch::finish() {
  tmp_a_ = ((x_ - tx_).square() + (y_ - ty_).square()).sqrt();
  const float wt = static_cast<float>(model_->config().weights.terminal);
  cost_ += wt * tmp_a_;
  if (record_) terms_.row(kTerminal) += wt * tmp_a_.transpose();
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
