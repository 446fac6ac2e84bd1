#include "harness/episode.h"

#include "harness/decision_watchdog.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <optional>
#include <stdexcept>

#include "core/json_reader.h"
#include "core/random.h"
#include "offroad/error.h"
#include "render/renderer.h"

namespace offroad {

namespace {
constexpr double kRadToDeg = 180.0 / M_PI;

// CPU seconds consumed by the calling thread: what one core spent, whatever else the machine runs
double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
}  // namespace

nlohmann::json EpisodeRecord::deterministic_json() const {
  nlohmann::json j = to_json(*this);
  j.erase("time_per_decision_ms");
  j.erase("wall_per_decision_ms");
  j.erase("wall_time_s");
  return j;
}

double episode_completion(Outcome outcome, double max_progress, double route_length) {
  if (outcome == Outcome::success) return 1.0;
  return std::clamp(max_progress / std::max(route_length, 1e-9), 0.0, 1.0);
}

nlohmann::json to_json(const EpisodeRecord& r) {
  nlohmann::json trajectory = nlohmann::json::array();
  for (const auto& p : r.trajectory) trajectory.push_back({std::round(p.x * 100) / 100, std::round(p.y * 100) / 100});
  return {{"suite", r.suite},
          {"category", r.category},
          {"route", r.route},
          {"route_index", r.route_index},
          {"controller", r.controller},
          {"seed", r.seed},
          {"outcome", outcome_name(r.outcome)},
          {"detail", r.detail},
          {"completion", r.completion},
          {"route_length_m", r.route_length_m},
          {"distance_m", r.distance_m},
          {"duration_s", r.duration_s},
          {"mean_speed", r.mean_speed},
          {"decisions", r.decisions},
          {"time_per_decision_ms", r.time_per_decision_ms},
          {"wall_per_decision_ms", r.wall_per_decision_ms},
          {"wall_time_s", r.wall_time_s},
          {"collisions", r.collisions},
          {"max_abs_roll_deg", r.max_abs_roll_deg},
          {"max_abs_pitch_deg", r.max_abs_pitch_deg},
          {"trajectory", trajectory}};
}

EpisodeRecord record_from_json(const nlohmann::json& j, const std::string& where) {
  JsonField f(j, where, "");
  EpisodeRecord r;
  r.suite = f["suite"].string();
  r.category = f["category"].string();
  r.route = f["route"].string();
  r.route_index = static_cast<int>(f["route_index"].integer(0, 1 << 30));
  r.controller = f["controller"].string();
  r.seed = f["seed"].unsigned_integer();
  const std::string outcome = f["outcome"].string();
  const auto parsed = outcome_from_name(outcome);
  if (!parsed || *parsed == Outcome::none) f["outcome"].fail("unknown outcome \"" + outcome + "\"");
  r.outcome = *parsed;
  r.detail = f.string_or("detail", "");
  r.completion = f["completion"].number(0.0, 1.0);
  r.route_length_m = f["route_length_m"].number(0.0);
  r.distance_m = f["distance_m"].number(0.0);
  r.duration_s = f["duration_s"].number(0.0);
  r.mean_speed = f["mean_speed"].number(0.0);
  r.decisions = static_cast<int>(f["decisions"].integer(0, 1 << 30));
  r.time_per_decision_ms = f["time_per_decision_ms"].number(0.0);
  r.wall_per_decision_ms = f.find("wall_per_decision_ms") ? f["wall_per_decision_ms"].number(0.0) : 0.0;
  r.wall_time_s = f["wall_time_s"].number(0.0);
  r.collisions = static_cast<int>(f["collisions"].integer(0, 1 << 30));
  r.max_abs_roll_deg = f["max_abs_roll_deg"].number(0.0, 360.0);
  r.max_abs_pitch_deg = f["max_abs_pitch_deg"].number(0.0, 360.0);
  if (auto t = f.find("trajectory")) {
    for (size_t i = 0; i < t->size(); ++i) {
      const JsonField p = t->at(i);
      // bounded far beyond any map (2 km at most), so that to_json's rounding cannot overflow
      r.trajectory.push_back({p.at(0).number(-1e7, 1e7), p.at(1).number(-1e7, 1e7)});
    }
  }
  return r;
}

struct ObservationBuilder::Impl {
  std::unique_ptr<Renderer> renderer;
  const mjModel* bound_model = nullptr;
};

ObservationBuilder::ObservationBuilder(ObservationSpec spec) : spec_(spec), impl_(std::make_unique<Impl>()) {}
ObservationBuilder::~ObservationBuilder() = default;

Observation ObservationBuilder::build(World& world) {
  Observation obs = world.observe(spec_);
  if (spec_.depth || spec_.rgb) {
    if (!impl_->renderer || impl_->bound_model != world.model()) {
      impl_->renderer = std::make_unique<Renderer>(world.model(), spec_.camera_width, spec_.camera_height);
      impl_->bound_model = world.model();
    }
    if (spec_.depth) obs.depth = impl_->renderer->depth(world.data(), spec_.camera_width, spec_.camera_height);
    if (spec_.rgb) obs.rgb = impl_->renderer->rgb(world.data(), spec_.camera_width, spec_.camera_height);
  }
  return obs;
}

EpisodeRecord run_episode(const Route& route, std::shared_ptr<const Terrain> terrain,
                          std::shared_ptr<Controller> controller_ptr, uint64_t seed, const EpisodeOptions& options,
                          const StepObserver& observer) {
  if (!controller_ptr) throw std::invalid_argument("run_episode: no controller");
  Controller& controller = *controller_ptr;
  using Clock = std::chrono::steady_clock;
  const auto wall_start = Clock::now();
  World world(route, terrain, options.world);
  world.reset(seed);

  EpisodeRecord record;
  record.route = route.id;
  record.category = route.category;
  record.controller = controller.name();
  record.seed = seed;
  record.route_length_m = route.length();

  // What the controller's context points into, owned apart from the World: a decision abandoned by
  // the watchdog may still read it after this episode (and its World) has ended.
  struct ContextData {
    Route route;
    std::shared_ptr<const Terrain> terrain;
  };
  const auto context_data = std::make_shared<const ContextData>(ContextData{world.route(), world.terrain_ptr()});
  EpisodeContext context;
  context.route = &context_data->route;
  context.terrain = context_data->terrain.get();
  context.vehicle = world.vehicle_info();
  context.control_dt = options.world.control_dt;
  context.seed = derive_seed(seed, {hash_name(route.id.c_str()), hash_name("controller")});

  double decision_seconds = 0.0, decision_cpu_seconds = 0.0;
  Outcome outcome = Outcome::none;
  std::string detail;
  // One call into the controller: a throw of any type (plugins are foreign code) ends the episode
  // as controller_error naming the call, and never leaves run_episode.
  auto contained = [&](const char* call, const auto& body) {
    try {
      body();
    } catch (const std::exception& e) {
      outcome = Outcome::controller_error;
      detail = std::string(call) + ": " + e.what();
    } catch (...) {
      outcome = Outcome::controller_error;
      detail = std::string(call) + ": unknown exception (not derived from std::exception)";
    }
  };
  contained("reset", [&] { controller.reset(context); });
  ObservationSpec spec;
  if (outcome == Outcome::none) contained("observation_spec", [&] { spec = controller.observation_spec(); });

  ObservationBuilder builder(spec);
  // With a decision limit, act() runs on the watchdog's helper thread (CPU time measured there), so
  // a call that never returns ends the episode at the limit; without one, on this thread.
  std::optional<DecisionWatchdog> watchdog;
  if (options.decision_time_limit_s > 0 && outcome == Outcome::none) watchdog.emplace(controller_ptr, context_data);
  double next_trace_time = 0.0;
  while (outcome == Outcome::none) {
    if (options.abandon && options.abandon->load(std::memory_order_relaxed)) throw EpisodeAbandoned();
    const VehicleState state = world.state();
    if (state.time >= next_trace_time) {
      record.trajectory.push_back(state.pose.position());
      next_trace_time += 1.0;
    }
    const Observation observation = builder.build(world);
    Action action;
    const auto t0 = Clock::now();
    if (watchdog) {
      const DecisionWatchdog::Decision d = watchdog->act(observation, options.decision_time_limit_s, options.abandon);
      decision_cpu_seconds += d.cpu_seconds;
      using Status = DecisionWatchdog::Status;
      if (d.status == Status::abandoned) throw EpisodeAbandoned();
      if (d.status == Status::failed) {
        outcome = Outcome::controller_error;
        detail = "act: " + d.error;
      } else if (d.status == Status::timed_out) {
        outcome = Outcome::controller_timeout;
        char limit[32];
        std::snprintf(limit, sizeof limit, "%g", options.decision_time_limit_s);
        detail = std::string("decision did not return within the limit ") + limit + " s (its thread was abandoned)";
      } else {
        action = d.action;
      }
    } else {
      const double cpu0 = thread_cpu_seconds();
      contained("act", [&] { action = controller.act(observation); });
      decision_cpu_seconds += thread_cpu_seconds() - cpu0;
    }
    const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    decision_seconds += seconds;
    ++record.decisions;
    if (outcome != Outcome::none) break;
    if (!std::isfinite(action.steer) || !std::isfinite(action.throttle)) {
      outcome = Outcome::controller_error;
      detail = "non-finite action (steer " + std::to_string(action.steer) + ", throttle " +
               std::to_string(action.throttle) + ")";
      break;
    }
    if (options.decision_time_limit_s > 0 && seconds > options.decision_time_limit_s) {
      outcome = Outcome::controller_timeout;
      detail = "decision took " + std::to_string(seconds) + " s (limit " + std::to_string(options.decision_time_limit_s) + " s)";
      break;
    }
    const StepResult step = world.step(action);
    if (observer) observer(world, observation, action, controller);
    if (step.outcome != Outcome::none) {
      outcome = step.outcome;
      detail = step.detail;
    }
  }

  record.trajectory.push_back(world.state().pose.position());
  record.outcome = outcome;
  record.detail = detail;
  record.completion = episode_completion(outcome, world.max_progress(), record.route_length_m);
  record.distance_m = world.distance_driven();
  record.duration_s = world.time();
  record.mean_speed = record.duration_s > 0 ? record.distance_m / record.duration_s : 0.0;
  record.time_per_decision_ms = record.decisions > 0 ? 1e3 * decision_cpu_seconds / record.decisions : 0.0;
  record.wall_per_decision_ms = record.decisions > 0 ? 1e3 * decision_seconds / record.decisions : 0.0;
  record.collisions = world.collisions();
  record.max_abs_roll_deg = world.max_abs_roll() * kRadToDeg;
  record.max_abs_pitch_deg = world.max_abs_pitch() * kRadToDeg;
  record.wall_time_s = std::chrono::duration<double>(Clock::now() - wall_start).count();
  return record;
}

}  // namespace offroad
