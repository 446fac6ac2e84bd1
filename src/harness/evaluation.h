// `offroad eval`: one controller on the first N routes of a suite, R episodes each, in parallel; a
// run can be resumed after a kill, split into shards (or MPI ranks) and the shards merged
// (docs/scaling.md).
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "harness/episode.h"
#include "harness/metrics.h"
#include "harness/run_files.h"
#include "harness/stop_request.h"
#include "offroad/registry.h"

namespace offroad {

/// Default per-decision wall-clock limit of `offroad eval` and `offroad table` (seconds): a hundred
/// times the slowest bundled controller's decision on a loaded machine.
constexpr double kDefaultDecisionLimit = 10.0;

struct EvalConfig {
  std::string controller;
  nlohmann::json controller_config = nlohmann::json::object();
  std::string suite;          ///< a suite name or a path to a suite file
  int routes = -1;            ///< first N routes (-1: all)
  int repeats = 1;            ///< episodes per route, seeds seed, seed+1, ...
  uint64_t seed = 0;
  int jobs = 1;               ///< parallel episodes
  std::filesystem::path out_dir;  ///< where run.json, episodes.jsonl and summary.json go (empty: nowhere)
  /// Continue the run already in out_dir: its recorded episodes are kept and not run again. Its
  /// run.json must describe this same run (InputError naming the first differing field otherwise).
  bool resume = false;
  /// Replace the run already in out_dir. Without it (or resume), a folder that holds a run is
  /// refused (InputError naming the run and both options).
  bool overwrite = false;
  /// Run only this shard of the episode list (episode k: shard k mod N). Under mpirun with several
  /// ranks the shard is the rank's and the records are gathered at rank 0, which writes the files.
  Shard shard;
  /// Position of this evaluation's first episode in a larger episode list (a table's), so that the
  /// shards of a table balance across its rows.
  size_t first_episode_index = 0;
  /// Polled before each episode (stop) and during it (abandon); nullptr: run to the end.
  StopRequest* stop = nullptr;
  /// decision_time_limit_s defaults to kDefaultDecisionLimit: a decision that hangs ends its episode
  /// instead of the run.
  EpisodeOptions episode = [] {
    EpisodeOptions o;
    o.decision_time_limit_s = kDefaultDecisionLimit;
    return o;
  }();
  bool progress = true;       ///< a line per finished episode on stderr
  /// Optional hook after each finished episode (the record is already written to disk).
  std::function<void(const EpisodeRecord&)> on_episode;
};

struct EvalResult {
  std::vector<EpisodeRecord> records;  ///< sorted by (route_index, seed)
  Metrics metrics;
  nlohmann::json summary;
  bool partial = false;       ///< stopped early: records hold only the episodes that finished
  int episodes_expected = 0;  ///< episodes of this run (of its shard, or of all ranks under MPI)
  /// This process is an MPI rank other than 0: records are its own shard's, nothing was written.
  bool secondary_rank = false;
};

/// Runs the evaluation. Validates everything (controller name and config, suite, counts) before any
/// episode runs or any file is created; throws InputError on bad input.
EvalResult run_evaluation(const EvalConfig& config, const ControllerRegistry& registry);

/// Combines the output folders of the shards of one run into `out` as if it had run in one piece:
/// run.json, episodes.jsonl (in episode-list order) and summary.json. Throws InputError naming the
/// folder and field when the shards come from different runs, or naming the episodes that are
/// missing or recorded twice.
EvalResult merge_evaluations(const std::filesystem::path& out, const std::vector<std::filesystem::path>& shard_dirs);

/// A plain-text table of metrics rows: name -> metrics.
std::string format_metrics_table(const std::vector<std::pair<std::string, Metrics>>& rows);

}  // namespace offroad
