#include "planning/planner_controllers.h"

#include <algorithm>
#include <cmath>

#include "offroad/error.h"
#include "planning/cem.h"
#include "planning/mppi.h"

namespace offroad {

namespace {

// Re-declares every parameter of `from` in `to` under `prefix`, with the same range and its current
// value as the default.
void mirror(const Parameters& from, const std::string& prefix, Parameters& to) {
  const nlohmann::json values = from.values();
  for (ParameterInfo p : from.declared()) {
    const std::string name = prefix + p.name;
    p.default_value = values.at(p.name);
    switch (p.type) {
      case ParameterInfo::Type::number:
        to.number(name, p.default_value.get<double>(), p.min, p.max, p.description);
        break;
      case ParameterInfo::Type::integer:
        to.integer(name, p.default_value.get<long long>(), static_cast<long long>(p.min),
                   static_cast<long long>(p.max), p.description);
        break;
      case ParameterInfo::Type::boolean:
        to.boolean(name, p.default_value.get<bool>(), p.description);
        break;
      case ParameterInfo::Type::string:
        to.string(name, p.default_value.get<std::string>(), p.choices, p.description);
        break;
    }
  }
}

// The values of the mirrored parameters, back under their own names.
nlohmann::json extract(const Parameters& from, const std::string& prefix, const Parameters& planner) {
  nlohmann::json out = nlohmann::json::object();
  const nlohmann::json values = from.values();
  for (const ParameterInfo& p : planner.declared()) out[p.name] = values.at(prefix + p.name);
  return out;
}

}  // namespace

PlannerController::PlannerController(std::string name, std::optional<DensePlannerKind> dense, long long dense_budget)
    : name_(std::move(name)), kind_(std::move(dense)) {
  mutable_parameters().number("replan_period", 0.2, 0.01, 60.0, "seconds between dense replans (>= 5 Hz by default)")
      .number("sparse_replan_period", 10.0, 0.1, 1000.0, "seconds between sparse replans")
      .number("sparse_deviation", 8.0, 0.5, 1000.0, "metres off the sparse waypoints that force a sparse replan")
      // the paper's hierarchy: the dense planner follows the sparse planner's waypoints; "route" (the
      // A* reference path) is kept for ablations, and makes every dense planner near-perfect
      .string("guidance", "sparse", {"route", "sparse"},
              "what the dense planner follows: MPPI-s waypoints (the paper's hierarchy) or the route's reference path");
  PidTracker::declare(mutable_parameters());
  StuckRecovery::declare(mutable_parameters());
  if (kind_) {
    if (kind_->declare) kind_->declare(mutable_parameters());
    dense_ = kind_->make(name_);
    // the declared default is what the controller reports, so set it through configure()
    dense_->mutable_parameters().configure({{"budget", dense_budget}}, name_);
    mirror(dense_->parameters(), "dense_", mutable_parameters());
  }
  sparse_ = std::make_unique<SparsePlanner>(name_ + " sparse");
  mirror(sparse_->parameters(), "sparse_", mutable_parameters());
}

void PlannerController::reset(const EpisodeContext& context) {
  if (!context.route || !context.terrain)
    throw InputError(name_ + ": needs the route and the terrain in the episode context");
  route_ = context.route;
  vehicle_ = context.vehicle;
  replan_period_ = parameters().get_number("replan_period");
  sparse_period_ = parameters().get_number("sparse_replan_period");
  sparse_deviation_ = parameters().get_number("sparse_deviation");
  use_sparse_guidance_ = !dense_ || parameters().get_string("guidance") == "sparse";
  tracker_.configure(parameters());
  tracker_.reset(context.vehicle, context.control_dt);
  recovery_.configure(parameters());
  recovery_.reset();

  std::shared_ptr<const TerrainGrid> grid;
  if (dense_) {
    dense_->mutable_parameters().configure(extract(parameters(), "dense_", dense_->parameters()), name_);
    grid = Planner::build_grid(*context.terrain, dense_->parameters());
    dense_->reset(grid, vehicle_, derive_seed(context.seed, {1}));
    if (kind_->prepare) kind_->prepare(*dense_, parameters(), context);
  }
  if (use_sparse_guidance_) {
    sparse_->mutable_parameters().configure(extract(parameters(), "sparse_", sparse_->parameters()), name_);
    const Parameters& sp = sparse_->parameters();
    // one grid for both when they sample the map alike
    if (!grid || Planner::grid_key(sp) != Planner::grid_key(dense_->parameters()))
      grid = Planner::build_grid(*context.terrain, sp);
    sparse_->reset(grid, vehicle_, derive_seed(context.seed, {2}));
  }
  have_dense_ = have_sparse_ = false;
  planned_speed_ = -1;
  sparse_waypoints_.clear();
  dense_plan_ = Plan{};
}

void PlannerController::replan_sparse(const ModelState& state, double time) {
  PlanRequest request;
  request.state = state;
  request.guidance = route_->reference_path;
  request.goal = route_->goal;
  request.time = time;
  Plan plan = sparse_->plan(request);
  sparse_waypoints_ = std::move(plan.waypoints);
  sparse_time_ = time;
  have_sparse_ = true;
  if (!dense_) {
    dense_plan_ = std::move(plan);
    tracker_.set_path(sparse_waypoints_);
  }
}

Action PlannerController::decide(const Observation& observation) {
  if (const std::optional<Action> reverse = recovery_.step(observation.state)) return *reverse;
  if (recovery_.ended()) {
    // backed out: both plans describe the pose the vehicle left, so replan from scratch
    have_sparse_ = have_dense_ = false;
    if (dense_) dense_->forget_solution();
    sparse_->forget_solution();
  }
  const double time = observation.state.time;
  const ModelState state = model_state_from(observation, vehicle_);
  if (use_sparse_guidance_) {
    bool due = !have_sparse_ || time - sparse_time_ >= sparse_period_ - 1e-9;
    if (!due && sparse_waypoints_.size() >= 2) {
      const Polyline path(sparse_waypoints_);
      const Vec2 p{state.x, state.y};
      due = (path.point_at(path.project(p)) - p).norm() > sparse_deviation_;
    }
    if (due) replan_sparse(state, time);
  }
  if (!dense_) return tracker_.track(observation.state);

  if (!have_dense_ || time - dense_time_ >= replan_period_ - 1e-9) {
    PlanRequest request;
    request.state = state;
    request.guidance = use_sparse_guidance_ ? sparse_waypoints_ : route_->reference_path;
    request.goal = route_->goal;
    request.time = time;
    dense_plan_ = dense_->plan(request);
    tracker_.set_path(dense_plan_.waypoints);
    // the tracker aims at the speed the plan expects about a second ahead
    const size_t ahead = std::min(dense_plan_.trajectory.size() - 1,
                                  static_cast<size_t>(std::lround(1.0 / dense_->model().config().dt)));
    planned_speed_ = dense_plan_.trajectory[ahead].speed;
    dense_time_ = time;
    have_dense_ = true;
  }
  return tracker_.track(observation.state, planned_speed_);
}

PlanView PlannerController::plan_view() const {
  PlanView view;
  view.waypoints = dense_ ? dense_plan_.waypoints : sparse_waypoints_;
  for (const ModelState& s : dense_plan_.trajectory) view.predicted_path.push_back({s.x, s.y});
  return view;
}

DensePlannerKind rl_mppi_planner() {
  DensePlannerKind kind;
  kind.make = [](const std::string& name) -> std::unique_ptr<Planner> {
    auto mppi = std::make_unique<MppiPlanner>(name);
    mppi->set_policy(std::make_shared<PurePursuitPolicy>());  // replaced by the `prior` at reset()
    return mppi;
  };
  kind.declare = [](Parameters& p) {
    p.string("prior", "pursuit", {},
             "RL+MPPI's rolled-out policy: \"pursuit\" (pure pursuit of the guidance) or \"teacher\" "
             "(the trained privileged policy; needs its checkpoint)")
        .string("prior_checkpoint", "", {}, "the prior's checkpoint (empty: baselines/teacher/seed0/policy.ckpt)");
  };
  kind.prepare = [](Planner& planner, const Parameters& p, const EpisodeContext& context) {
    // a new prior per episode: it may hold per-route state (the terrain it reads)
    static_cast<MppiPlanner&>(planner).set_policy(
        make_rollout_prior(p.get_string("prior"), p.get_string("prior_checkpoint"), context));
  };
  return kind;
}

ControllerFactory planner_controller(std::string name, std::string description, DensePlannerKind dense,
                                     long long dense_budget) {
  ControllerFactory f;
  f.name = name;
  f.description = std::move(description);
  f.create = [name = std::move(name), dense = std::move(dense), dense_budget] {
    return std::make_unique<PlannerController>(name, dense, dense_budget);
  };
  return f;
}

ControllerFactory sparse_planner_controller(std::string name, std::string description) {
  ControllerFactory f;
  f.name = name;
  f.description = std::move(description);
  f.create = [name = std::move(name)] { return std::make_unique<PlannerController>(name, std::nullopt); };
  return f;
}

}  // namespace offroad
