#include "planning/planner.h"

#include "planning/cost_to_go.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "offroad/error.h"

// See planning_model.cc: the pragma makes GCC vectorise these per-sample loops.
#define OFFROAD_SIMD _Pragma("omp simd")

namespace offroad {

namespace {
// Samples per chunk: the unit of parallel work and of random streams. Fixed, so that the result does
// not depend on how many threads share the chunks.
constexpr int kChunk = 128;
}  // namespace

Planner::Planner(std::string name, const Defaults& d) : name_(std::move(name)) {
  const long long big = std::numeric_limits<int>::max();
  parameters_.integer("budget", d.budget, 1, big, "model-step evaluations per plan (samples x horizon x iterations)")
      .integer("horizon", d.horizon, 1, 100000, "model steps per rollout")
      .integer("iterations", d.iterations, 1, 1000, "optimiser iterations per plan")
      .integer("threads", 1, 1, 256, "threads spreading the rollouts (results do not depend on it)")
      .number("steer_sigma", d.steer_sigma, 0.0, 2.0, "standard deviation of the steering noise")
      .number("throttle_sigma", d.throttle_sigma, 0.0, 2.0, "standard deviation of the throttle noise")
      .number("noise_correlation", 0.8, 0.0, 0.999,
              "AR(1) coefficient of the noise between consecutive steps (0: white); white noise on a "
              "rate-limited steering mostly pays the smoothness cost")
      .number("waypoint_spacing", d.waypoint_spacing, 0.1, 1000.0, "metres between emitted waypoints")
      .number("lookahead", 0.0, 0.0, 100000.0,
              "metres along the guidance to the target point (0: 1.25 x horizon time x target speed)")
      .number("grid_cell", 0.5, 0.05, 20.0, "planning grid spacing, metres")
      .number("obstacle_distance_cap", 8.0, 0.5, 100.0, "obstacle distances are computed out to this, metres")
      .boolean("steep_obstacles", true,
               "cells too steep for any heading (the route generator's) count as obstacles, as ditch cells do")
      .boolean("cost_to_go", d.cost_to_go,
               "score progress by the cheapest drivable way left to the goal (a Dijkstra field over the planning "
               "grid, cost_to_go.h) instead of the straight distance to the target point; the path term is off");
  ModelConfig::declare(parameters_, d.dt, d.target_speed);
}

Planner::~Planner() = default;

InputError Planner::input_error(const std::string& parameter, const std::string& what) const {
  return InputError(name_ + ": parameter \"" + parameter + "\" " + what);
}

std::shared_ptr<const TerrainGrid> Planner::build_grid(const Terrain& terrain, const Parameters& params) {
  auto grid = std::make_shared<TerrainGrid>();
  grid->build(terrain, params.get_number("grid_cell"), params.get_number("obstacle_distance_cap"),
              params.get_boolean("steep_obstacles"));
  return grid;
}

std::string Planner::grid_key(const Parameters& params) {
  return std::to_string(params.get_number("grid_cell")) + "/" + std::to_string(params.get_number("obstacle_distance_cap")) +
         (params.get_boolean("steep_obstacles") ? "/steep" : "");
}

void Planner::reset(const Terrain& terrain, const VehicleInfo& vehicle, uint64_t seed) {
  reset(build_grid(terrain, parameters_), vehicle, seed);
}

void Planner::reset(std::shared_ptr<const TerrainGrid> grid, const VehicleInfo& vehicle, uint64_t seed) {
  const Parameters& p = parameters_;
  horizon_ = static_cast<int>(p.get_integer("horizon"));
  iterations_ = static_cast<int>(p.get_integer("iterations"));
  configure_algorithm(p);
  const long long budget = p.get_integer("budget");
  const long long per_sample = static_cast<long long>(horizon_) * iterations_;
  samples_ = static_cast<int>(std::min<long long>(budget / per_sample, std::numeric_limits<int>::max()));
  if (samples_ < minimum_samples())
    throw input_error("budget", "= " + std::to_string(budget) + " gives " + std::to_string(samples_) +
                                    " samples at horizon " + std::to_string(horizon_) + " x " +
                                    std::to_string(iterations_) + " iterations; at least " +
                                    std::to_string(minimum_samples()) + " are needed");
  threads_ = static_cast<int>(p.get_integer("threads"));
  steer_sigma_ = p.get_number("steer_sigma");
  throttle_sigma_ = p.get_number("throttle_sigma");
  noise_correlation_ = p.get_number("noise_correlation");
  waypoint_spacing_ = p.get_number("waypoint_spacing");
  lookahead_ = p.get_number("lookahead");
  use_cost_to_go_ = p.get_boolean("cost_to_go");
  cost_to_go_.reset();

  model_ = std::make_shared<PlanningModel>(ModelConfig::from(p, vehicle), std::move(grid));
  rng_.reseed(derive_seed(seed, {hash_name(name_.c_str())}));
  pool_ = threads_ > 1 ? std::make_unique<ThreadPool>(threads_, ThreadPool::Caller::works) : nullptr;
  batches_.assign(threads_, RolloutBatch{});
  nominal_steer_.assign(horizon_, 0.0f);
  nominal_throttle_.assign(horizon_, 0.0f);
  have_solution_ = false;
  solution_time_ = 0;
  progress_ = 0;
}

void Planner::warm_start(double time) {
  if (!have_solution_) {
    std::fill(nominal_steer_.begin(), nominal_steer_.end(), 0.0f);
    std::fill(nominal_throttle_.begin(), nominal_throttle_.end(), 0.0f);
    return;
  }
  const double elapsed = (time - solution_time_) / model_->config().dt;
  const int shift = std::clamp(static_cast<int>(std::lround(elapsed)), 0, horizon_ - 1);
  if (shift == 0) return;
  // the steps already executed drop off the front; the tail repeats the last control
  for (auto* u : {&nominal_steer_, &nominal_throttle_}) {
    std::rotate(u->begin(), u->begin() + shift, u->end());
    std::fill(u->end() - shift, u->end(), (*u)[horizon_ - 1 - shift]);
  }
}

RolloutTarget Planner::make_target(const PlanRequest& request, const Polyline& guidance, const Vec2& position) {
  const ModelConfig& c = model_->config();
  double s0 = guidance.project(position, progress_ - 10.0, progress_ + 80.0);
  if ((guidance.point_at(s0) - position).norm() > 30.0) s0 = guidance.project(position);
  progress_ = s0;
  const double lookahead =
      lookahead_ > 0 ? lookahead_ : std::max(8.0, 1.25 * horizon_ * c.dt * c.target_speed);
  RolloutTarget t;
  t.target_speed = c.target_speed;
  t.target = s0 + lookahead >= guidance.length() ? request.goal : guidance.point_at(s0 + lookahead);
  t.line_origin = guidance.point_at(s0);
  const Vec2 d = t.target - t.line_origin;
  const double n = d.norm();
  t.line_direction = n > 1e-6 ? (1.0 / n) * d : Vec2{std::cos(request.state.yaw), std::sin(request.state.yaw)};
  if (use_cost_to_go_) {
    // one field per goal: built at the first plan of an episode (a few milliseconds), then reused
    if (!cost_to_go_ || cost_to_go_->goal() != request.goal)
      cost_to_go_ = std::make_shared<const CostToGo>(model_->grid(), request.goal);
    t.cost_to_go = cost_to_go_;
  }
  return t;
}

Plan Planner::plan(const PlanRequest& request) {
  OFFROAD_CHECK(model_ != nullptr, name_ + ": plan() before reset()");
  const ModelState& s = request.state;
  for (double v : {s.x, s.y, s.yaw, s.speed, s.steer, s.throttle, request.goal.x, request.goal.y, request.time})
    if (!std::isfinite(v)) throw InputError(name_ + ": plan request has a non-finite state, goal or time");

  // a path whose guidance changed (a new sparse plan) restarts the progress along it
  const Vec2 position{s.x, s.y};
  std::vector<Vec2> points = request.guidance;
  if (points.empty()) points = {position, request.goal};
  const bool same_guidance = points.size() == guidance_size_ && points.front() == guidance_front_ &&
                             points.back() == guidance_back_;
  if (!same_guidance) progress_ = 0;
  guidance_size_ = points.size();
  guidance_front_ = points.front();
  guidance_back_ = points.back();
  const Polyline guidance(std::move(points));

  warm_start(request.time);
  const RolloutTarget target = make_target(request, guidance, position);
  optimise(request, s, target);

  Plan out;
  out.controls.resize(horizon_);
  for (int t = 0; t < horizon_; ++t) out.controls[t] = {nominal_steer_[t], nominal_throttle_[t]};
  const Rollout rollout = model_->simulate(s, target, out.controls);
  out.trajectory = rollout.states;
  out.cost = rollout.cost;
  out.target = target;
  out.waypoints = make_waypoints(request, rollout);
  out.model_steps = budget();
  have_solution_ = true;
  solution_time_ = request.time;
  return out;
}

std::vector<Vec2> Planner::make_waypoints(const PlanRequest& request, const Rollout& rollout) const {
  std::vector<Vec2> points;
  points.reserve(rollout.states.size());
  for (const ModelState& m : rollout.states) points.push_back({m.x, m.y});
  return resample_by_arc_length(points, waypoint_spacing_);
}

void Planner::fill_normal_pairs(Rng& rng, int n, float* out_a, float* out_b) {
  // Box-Muller on 24-bit uniforms in blocks on the stack: the draws are serial, the transcendental
  // part runs over the block in loops the compiler vectorises (sin and cos of 2 pi u by quadrant and
  // a polynomial on [-pi/4, pi/4], so no range reduction or library call), which matters because the
  // dense planners draw two normals per sample and step: 800 000 per replan
  constexpr int kBlock = 64;
  alignas(16) float u1[kBlock], u2[kBlock];
  for (int begin = 0; begin < n; begin += kBlock) {
    const int m = std::min(kBlock, n - begin);
    for (int i = 0; i < m; ++i) {
      const uint64_t r = rng.next_u64();
      u1[i] = (static_cast<float>(r >> 40) + 1.0f) * 0x1.0p-24f;          // (0, 1]
      u2[i] = static_cast<float>((r >> 16) & 0xffffffu) * 0x1.0p-24f;     // [0, 1)
    }
    Eigen::Map<Eigen::ArrayXf> radius(u1, m);
    radius = (-2.0f * radius.log()).sqrt();
    float* __restrict a = out_a + begin;
    float* __restrict b = out_b + begin;
OFFROAD_SIMD
    for (int i = 0; i < m; ++i) {
      // 2 pi u = quadrant q * pi/2 + phi with |phi| <= pi/4
      const int q = static_cast<int>(4.0f * u2[i] + 0.5f);   // 0..4 (4 is quadrant 0 again)
      const float phi = static_cast<float>(2.0 * M_PI) * (u2[i] - 0.25f * static_cast<float>(q));
      const float p = phi * phi;
      const float sin_phi =
          phi * (1.0f + p * (-1.0f / 6 + p * (1.0f / 120 + p * (-1.0f / 5040 + p * (1.0f / 362880)))));
      const float cos_phi = 1.0f + p * (-0.5f + p * (1.0f / 24 + p * (-1.0f / 720 + p * (1.0f / 40320))));
      const bool swap = (q & 1) != 0, negate_cos = ((q + 1) & 2) != 0, negate_sin = (q & 2) != 0;
      const float c = swap ? sin_phi : cos_phi, s = swap ? cos_phi : sin_phi;
      a[i] = u1[i] * (negate_cos ? -c : c);
      b[i] = u1[i] * (negate_sin ? -s : s);
    }
  }
}

void Planner::fill_noise(Rng& rng, int n, float* steer, float* throttle, size_t stride) const {
  const float a = static_cast<float>(noise_correlation_);
  const float b = std::sqrt(1.0f - a * a);
  for (int t = 0; t < horizon_; ++t) {
    float* __restrict s = steer + t * stride;
    float* __restrict u = throttle + t * stride;
    fill_normal_pairs(rng, n, s, u);
    if (t == 0) continue;
    const float* __restrict ps = s - stride;
    const float* __restrict pu = u - stride;
OFFROAD_SIMD
    for (int k = 0; k < n; ++k) {
      s[k] = a * ps[k] + b * s[k];
      u[k] = a * pu[k] + b * u[k];
    }
  }
}

const SampleSet& Planner::sample_and_evaluate(int count, const ModelState& start, const RolloutTarget& target,
                                              const FillChunk& fill) {
  SampleSet& set = last_samples_;
  set.count = count;
  set.horizon = horizon_;
  const size_t total = static_cast<size_t>(count) * horizon_;
  if (set.steer.size() != total) {
    set.steer.resize(total);
    set.throttle.resize(total);
  }
  set.costs.resize(count);
  const uint64_t iteration_seed = rng_.next_u64();
  const int chunks = (count + kChunk - 1) / kChunk;
  auto run_chunk = [&](size_t chunk, int worker) {
    const int first = static_cast<int>(chunk) * kChunk;
    const int n = std::min(kChunk, count - first);
    Rng rng(derive_seed(iteration_seed, {chunk}));
    float* steer = set.steer.data() + first;
    float* throttle = set.throttle.data() + first;
    fill_noise(rng, n, steer, throttle, count);
    fill(first, n, steer, throttle, count, rng);
    RolloutBatch& batch = batches_[worker];
    batch.start(*model_, start, target, n);
    for (int t = 0; t < horizon_; ++t) batch.step(steer + static_cast<size_t>(t) * count, throttle + static_cast<size_t>(t) * count);
    batch.finish();
    std::copy_n(batch.costs().data(), n, set.costs.data() + first);
  };
  if (pool_)
    pool_->parallel_for(chunks, run_chunk);
  else
    for (int c = 0; c < chunks; ++c) run_chunk(c, 0);
  return set;
}

std::vector<Vec2> resample_by_arc_length(const std::vector<Vec2>& points, double spacing) {
  std::vector<Vec2> out;
  if (points.empty()) return out;
  out.push_back(points.front());
  double carried = 0.0;   // arc length since the last emitted point
  for (size_t i = 1; i < points.size(); ++i) {
    const Vec2 a = points[i - 1], b = points[i];
    const double seg = (b - a).norm();
    double along = spacing - carried;
    while (along <= seg) {
      out.push_back(a + (along / seg) * (b - a));
      along += spacing;
    }
    carried = seg - (along - spacing);
  }
  if ((points.back() - out.back()).norm() > 1e-3 * spacing || out.size() == 1) out.push_back(points.back());
  return out;
}

}  // namespace offroad
