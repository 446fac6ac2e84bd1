// One episode: a controller drives a route in a World until an outcome; the result is a flat record.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "offroad/controller.h"
#include "sim/world.h"

namespace offroad {

/// Everything the benchmark keeps of an episode (one line of episodes.jsonl).
struct EpisodeRecord {
  std::string suite;
  std::string category;
  std::string route;
  int route_index = 0;
  std::string controller;
  uint64_t seed = 0;
  Outcome outcome = Outcome::none;
  std::string detail;              ///< why it ended (the MuJoCo warning, the controller's exception, ...)
  double completion = 0.0;         ///< the completion metric (docs/metrics.md); 1.0 on success only
  double route_length_m = 0.0;
  /// Furthest arc length along the reference path reached within its corridor (CompletionTracker);
  /// -1 in records of older runs, which did not keep it.
  double corridor_progress_m = -1.0;
  /// Closest approach of the chassis to the goal, metres; -1 in records of older runs.
  double min_goal_distance_m = -1.0;
  double distance_m = 0.0;         ///< distance driven
  double duration_s = 0.0;         ///< simulated time
  double mean_speed = 0.0;         ///< distance_m / duration_s
  int decisions = 0;               ///< controller act() calls
  /// Mean CPU time of the thread calling act(), per decision (timing field): the paper's "ti on one
  /// core", robust to a shared machine's load. Work a controller hands to other threads is not in it
  /// (the bundled controllers run single-threaded under the harness); see wall_per_decision_ms.
  double time_per_decision_ms = 0.0;
  double wall_per_decision_ms = 0.0;  ///< mean wall-clock per act() (timing field)
  double wall_time_s = 0.0;        ///< whole episode wall-clock (timing field)
  int collisions = 0;
  double max_abs_roll_deg = 0.0;
  double max_abs_pitch_deg = 0.0;
  std::vector<Vec2> trajectory;    ///< chassis positions once per simulated second, for route maps

  /// The record without its timing fields, for reproducibility comparisons.
  nlohmann::json deterministic_json() const;
};

/// One field of EpisodeRecord as a line of episodes.jsonl holds it, declared once: to_json,
/// record_from_json and deterministic_json all follow record_fields(), so a new field is one row
/// there (and its line in docs/metrics.md).
struct RecordField {
  using Member = std::variant<std::string EpisodeRecord::*, int EpisodeRecord::*, uint64_t EpisodeRecord::*,
                              double EpisodeRecord::*, Outcome EpisodeRecord::*, std::vector<Vec2> EpisodeRecord::*>;
  const char* key;
  Member member;
  double min = 0.0, max = 0.0;  ///< the accepted range of a number or an integer
  bool timing = false;          ///< varies from run to run: left out of deterministic_json
  /// May be absent (records of older runs have no wall_per_decision_ms): read as the default.
  bool optional = false;
};
/// Every field of an episode record, in the order records are read (the first bad one is named).
const std::vector<RecordField>& record_fields();

nlohmann::json to_json(const EpisodeRecord& record);
/// Parses a record written by to_json. Throws InputError naming `where` and the field.
EpisodeRecord record_from_json(const nlohmann::json& j, const std::string& where);

struct EpisodeOptions {
  WorldOptions world;
  /// Per-decision wall-clock limit in seconds (0: none). Exceeding it ends the episode as
  /// controller_timeout, also when act() never returns (decision_watchdog.h); while it waits for a
  /// decision the episode polls `abandon` every 50 ms.
  double decision_time_limit_s = 0.0;
  /// When it becomes true (a second Ctrl-C), the episode stops at its next control step and
  /// run_episode throws EpisodeAbandoned: an unfinished episode has no record.
  const std::atomic<bool>* abandon = nullptr;
};

/// Thrown by run_episode when EpisodeOptions::abandon was set.
struct EpisodeAbandoned : std::runtime_error {
  EpisodeAbandoned() : std::runtime_error("episode abandoned") {}
};

/// Called after every control step (for videos and live displays).
using StepObserver = std::function<void(const World& world, const Observation& observation, const Action& action,
                                        const Controller& controller)>;

/// Runs one episode to its end. Controller faults (exceptions, non-finite actions, timeouts) end the
/// episode with a controller_* outcome; they are never propagated. The controller is shared because
/// with a decision limit a call that never returns keeps it alive on an abandoned thread
/// (decision_watchdog.h); that path throws TooManyStuckDecisions once too many are stuck.
EpisodeRecord run_episode(const Route& route, std::shared_ptr<const Terrain> terrain,
                          std::shared_ptr<Controller> controller, uint64_t seed, const EpisodeOptions& options = {},
                          const StepObserver& observer = {});

}  // namespace offroad
