#include "harness/episode.h"

#include "harness/decision_watchdog.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>
#include <optional>
#include <stdexcept>

#include "core/json_reader.h"
#include "core/random.h"
#include "episode/episode_core.h"
#include "offroad/error.h"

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

const std::vector<RecordField>& record_fields() {
  using R = EpisodeRecord;
  constexpr double kCount = 1 << 30, kNone = std::numeric_limits<double>::infinity();
  static const std::vector<RecordField> fields = {
      {"suite", &R::suite},
      {"category", &R::category},
      {"route", &R::route},
      {"route_index", &R::route_index, 0, kCount},
      {"controller", &R::controller},
      {"seed", &R::seed},
      {"outcome", &R::outcome},
      {"detail", &R::detail, 0, 0, false, true},
      {"completion", &R::completion, 0.0, 1.0},
      {"route_length_m", &R::route_length_m, 0.0, kNone},
      {"corridor_progress_m", &R::corridor_progress_m, -1.0, kNone, false, true},
      {"min_goal_distance_m", &R::min_goal_distance_m, -1.0, kNone, false, true},
      {"distance_m", &R::distance_m, 0.0, kNone},
      {"duration_s", &R::duration_s, 0.0, kNone},
      {"mean_speed", &R::mean_speed, 0.0, kNone},
      {"decisions", &R::decisions, 0, kCount},
      {"time_per_decision_ms", &R::time_per_decision_ms, 0.0, kNone, true},
      {"wall_per_decision_ms", &R::wall_per_decision_ms, 0.0, kNone, true, true},
      {"wall_time_s", &R::wall_time_s, 0.0, kNone, true},
      {"collisions", &R::collisions, 0, kCount},
      {"max_abs_roll_deg", &R::max_abs_roll_deg, 0.0, 360.0},
      {"max_abs_pitch_deg", &R::max_abs_pitch_deg, 0.0, 360.0},
      // bounded far beyond any map (2 km at most), so that to_json's rounding cannot overflow
      {"trajectory", &R::trajectory, -1e7, 1e7, false, true},
  };
  return fields;
}

nlohmann::json EpisodeRecord::deterministic_json() const {
  nlohmann::json j = to_json(*this);
  for (const RecordField& field : record_fields())
    if (field.timing) j.erase(field.key);
  return j;
}

namespace {
// A field's value in JSON, and back (through `value`, which names the file and field on error).
nlohmann::json field_json(const std::string& v) { return v; }
nlohmann::json field_json(int v) { return v; }
nlohmann::json field_json(uint64_t v) { return v; }
nlohmann::json field_json(double v) { return v; }
nlohmann::json field_json(Outcome v) { return outcome_name(v); }
nlohmann::json field_json(const std::vector<Vec2>& trajectory) {
  // centimetres are plenty for a route map and keep episodes.jsonl small
  nlohmann::json j = nlohmann::json::array();
  for (const auto& p : trajectory) j.push_back({std::round(p.x * 100) / 100, std::round(p.y * 100) / 100});
  return j;
}

void read_field(const JsonField& value, const RecordField&, std::string& out) { out = value.string(); }
void read_field(const JsonField& value, const RecordField& field, int& out) {
  out = static_cast<int>(value.integer(static_cast<long long>(field.min), static_cast<long long>(field.max)));
}
void read_field(const JsonField& value, const RecordField&, uint64_t& out) { out = value.unsigned_integer(); }
void read_field(const JsonField& value, const RecordField& field, double& out) { out = value.number(field.min, field.max); }
void read_field(const JsonField& value, const RecordField&, Outcome& out) {
  const std::string name = value.string();
  const auto parsed = outcome_from_name(name);
  if (!parsed || *parsed == Outcome::none) value.fail("unknown outcome \"" + name + "\"");
  out = *parsed;
}
void read_field(const JsonField& value, const RecordField& field, std::vector<Vec2>& out) {
  for (size_t i = 0; i < value.size(); ++i) {
    const JsonField p = value.at(i);
    out.push_back({p.at(0).number(field.min, field.max), p.at(1).number(field.min, field.max)});
  }
}
}  // namespace

nlohmann::json to_json(const EpisodeRecord& r) {
  nlohmann::json j = nlohmann::json::object();
  for (const RecordField& field : record_fields())
    std::visit([&](auto member) { j[field.key] = field_json(r.*member); }, field.member);
  return j;
}

EpisodeRecord record_from_json(const nlohmann::json& j, const std::string& where) {
  JsonField f(j, where, "");
  EpisodeRecord r;
  for (const RecordField& field : record_fields()) {
    const std::optional<JsonField> value = field.optional ? f.find(field.key) : std::optional<JsonField>(f[field.key]);
    if (value) std::visit([&](auto member) { read_field(*value, field, r.*member); }, field.member);
  }
  return r;
}

EpisodeRecord run_episode(const Route& route, std::shared_ptr<const Terrain> terrain,
                          std::shared_ptr<Controller> controller_ptr, uint64_t seed, const EpisodeOptions& options,
                          const StepObserver& observer) {
  if (!controller_ptr) throw std::invalid_argument("run_episode: no controller");
  Controller& controller = *controller_ptr;
  using Clock = std::chrono::steady_clock;
  const auto wall_start = Clock::now();
  EpisodeCore core;
  core.start(std::make_unique<World>(route, terrain, options.world), seed);
  const World& world = core.world();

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
  EpisodeContext context = core.context(derive_seed(seed, {hash_name(route.id.c_str()), hash_name("controller")}));
  context.route = &context_data->route;
  context.terrain = context_data->terrain.get();

  double decision_seconds = 0.0, decision_cpu_seconds = 0.0;
  Outcome outcome = Outcome::none;
  std::string detail;
  // One call into the controller: a throw of any type (plugins are foreign code) ends the episode
  // as controller_error naming the call, and never leaves run_episode.
  auto contained = [&](const char* call, const auto& body) {
    try {
      body();
    } catch (const NonFiniteAction& e) {
      // the action contract's own fault (Controller::act), named as such rather than by the call
      outcome = Outcome::controller_error;
      detail = e.what();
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
    const Observation observation = core.observe(spec);
    Action action;
    const auto t0 = Clock::now();
    if (watchdog) {
      const DecisionWatchdog::Decision d = watchdog->act(observation, options.decision_time_limit_s, options.abandon);
      decision_cpu_seconds += d.cpu_seconds;
      using Status = DecisionWatchdog::Status;
      if (d.status == Status::abandoned) throw EpisodeAbandoned();
      if (d.status == Status::failed) {
        contained("act", [&] { std::rethrow_exception(d.error); });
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
    if (options.decision_time_limit_s > 0 && seconds > options.decision_time_limit_s) {
      outcome = Outcome::controller_timeout;
      detail = "decision took " + std::to_string(seconds) + " s (limit " + std::to_string(options.decision_time_limit_s) + " s)";
      break;
    }
    const StepResult step = core.step(action);
    if (observer) observer(world, observation, action, controller);
    if (step.outcome != Outcome::none) {
      outcome = step.outcome;
      detail = step.detail;
    }
  }

  record.trajectory.push_back(world.state().pose.position());
  record.outcome = outcome;
  record.detail = detail;
  // the World's own outcome is none when the controller ended the episode: completion from `outcome`
  record.completion = world.completion_tracker().completion(outcome);
  record.corridor_progress_m = world.completion_tracker().corridor_progress();
  record.min_goal_distance_m = world.completion_tracker().min_goal_distance();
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
