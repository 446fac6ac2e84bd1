// `offroad scaling`: success against training length (issue 18). Every kept checkpoint of a set
// of training runs (DIR/checkpoints/policy-<steps>.ckpt, learning/training_options.h, and the
// run's final policy.ckpt) is evaluated on a validation suite and on test suites, as a comparison
// table of generated rows (harness/table.h: the same run store, resume and intervals): one row per
// bundled row and step count, its seeds the runs that kept a checkpoint at those steps, so a cell
// pools its seeds with the table's cluster bootstrap and lists each seed's value. Then reported as
// <out>.{md,csv} and <out>.png (success against env steps, seeds thin, their mean thick, the
// reference rows as lines) and <out>-hours.png (against training hours); each run's checkpoint is
// chosen on the validation suite, and a run whose validation success still rose by more than
// `plateau_gain` over the last third of its steps is reported as still improving.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "harness/metrics.h"
#include "harness/table.h"
#include "offroad/registry.h"

namespace offroad {

/// A training run to follow: its folder and the row of baselines/rows.json it trains.
struct ScalingRun {
  std::string row;
  std::filesystem::path folder;
};

struct ScalingConfig : GeneratedTableOptions {
  std::vector<ScalingRun> runs;
  /// The suite checkpoints are chosen on (evaluated first; must not be a test suite).
  std::string validation_suite = "validation-large";
  /// The suites the curves are drawn for.
  std::vector<std::string> test_suites = {"slopes-test", "obstacles-test", "hybrid-test"};
  /// Rows of baselines/rows.json drawn as horizontal lines (evaluated on every suite).
  std::vector<std::string> references = {"teacher"};
  /// A run has plateaued when the best validation success of its last third of steps exceeds the
  /// best before it by no more than this.
  double plateau_gain = 0.03;
  /// The files' prefix: <out>.md, <out>.csv, <out>.png, <out>-hours.png; the evaluations go to
  /// <out>-runs/ (a table folder).
  std::filesystem::path out = "out/scaling";
};

/// One checkpoint of a run.
struct ScalingCheckpoint {
  std::filesystem::path file;
  long long env_steps = 0;
  uint64_t seed = 0;
  double train_hours = 0.0;  ///< wall-clock hours of training up to it, summed over the run's segments
};

/// A run's checkpoints by env steps: the kept ones and its final policy.ckpt (when its steps are
/// not among them), each with the seed its metadata records. InputError naming the folder if it
/// holds none, or a checkpoint that cannot be read.
std::vector<ScalingCheckpoint> scaling_checkpoints(const std::filesystem::path& run_folder);

/// Hours of training at each iteration's env steps, from the run's training.csv (wall_time_s
/// restarts at each resumed segment; the segments are summed). Empty if there is no training.csv.
std::map<long long, double> training_hours(const std::filesystem::path& run_folder);

/// Whether a validation curve has plateaued.
struct PlateauVerdict {
  enum class Status { plateau, improving, too_short } status = Status::too_short;
  long long best_steps = 0;   ///< the checkpoint chosen: the highest success, the earliest of equals
  double best_success = 0.0;
  double gain = 0.0;          ///< best of the last third minus best before it
};
/// `curve` is (env steps, success) ascending in steps. Too short below 3 points or when no point
/// lies in the first two thirds of the last step count; otherwise plateau when gain <= max_gain.
PlateauVerdict plateau_verdict(const std::vector<std::pair<long long, double>>& curve, double max_gain);
const char* status_name(PlateauVerdict::Status status);

/// The generated rows (the format of baselines/rows.json): per run row and step count one learned
/// row with explicit per-seed checkpoints ("checkpoints"), named "<row>@<steps>", then the
/// reference rows as they are. InputError naming an unknown row, a row without a method or a
/// folder without checkpoints, or two runs of one row with the same seed.
nlohmann::json scaling_rows(const ScalingConfig& config, const std::filesystem::path& rows_folder);

struct ScalingPoint {
  std::string row;     ///< the bundled row
  std::string name;    ///< the generated row
  long long env_steps = 0;
  std::vector<uint64_t> seeds;
  std::vector<double> seed_hours;  ///< training hours of each seed at this checkpoint
  /// per suite: pooled success (interval over routes and seeds), completion, and each seed's success
  std::map<std::string, Estimate> success, completion;
  std::map<std::string, std::vector<double>> seed_success;
};

struct ScalingResult : GeneratedTableProgress {
  std::vector<ScalingPoint> points;      ///< by row, then steps
  std::map<std::string, std::map<std::string, Estimate>> references;  ///< row -> suite -> success
  struct RunVerdict {
    std::string row;
    uint64_t seed = 0;
    std::filesystem::path folder;
    long long last_steps = 0;
    PlateauVerdict verdict;
  };
  std::vector<RunVerdict> verdicts;
  std::string markdown;
  std::string files_written;
};

/// Evaluates the rows (run_table into <out>-runs/), then writes the files. Validates the config
/// (the runs, their checkpoints, the suites) before any episode runs.
ScalingResult run_scaling(const ScalingConfig& config, const ControllerRegistry& registry);

/// The figure: one panel per test suite, success against env steps (by_hours false, log scale) or
/// training hours, a thin line per seed, the seeds' mean thick with its interval, each reference
/// row a dashed horizontal line. InputError when there are no points.
void write_scaling_figure(const ScalingResult& result, const std::vector<std::string>& suites, bool by_hours,
                          const std::filesystem::path& file);

}  // namespace offroad
