// `offroad table`: rows (baselines/rows.json, harness/table_rows.h) x the suites of its views
// (harness/table_suites.h: the large held-out test suites and the paper view), each
// (row, seed, suite) an evaluation folder of the run store (harness/run_store.h) under OUT/runs/ ->
// the report OUT/<name>.{md,json,csv} (harness/table_report.h), with the paper's numbers
// (baselines/paper_tables.json) beside ours, and its pictures (harness/figures.h):
// OUT/routes_<suite>.png and OUT/learning_curves.png.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "harness/evaluation.h"
#include "harness/run_files.h"
#include "harness/stop_request.h"
#include "harness/table_rows.h"
#include "harness/table_suites.h"
#include "offroad/registry.h"

namespace offroad {

struct TableConfig {
  std::string rows = "all";
  /// Optional extra rows file (format of baselines/rows.json), appended to the bundled rows; row
  /// names must stay unique across both.
  std::filesystem::path rows_file;
  /// Suite names or files, in table order (select_table_suites resolves `--suites`); by default
  /// both views, the large one for the rows of large_rows only.
  std::vector<std::string> suites = select_table_suites("default").suites;
  /// Row selector (select_rows, over every row of the table's rows files) of the rows evaluated on
  /// the large view's suites; the other rows skip those suites. Empty: every row runs every suite.
  std::string large_rows = kDefaultLargeRows;
  int repeats = 1;
  int routes = -1;
  uint64_t seed = 0;
  int jobs = 2;
  /// Per-decision wall-clock limit (seconds, 0: none): EpisodeOptions::decision_time_limit_s.
  double decision_time_limit_s = kDefaultDecisionLimit;
  /// Relative to the working directory. Not results/: that holds the committed reference table,
  /// and a user's run (with its machine's timings) must not read as an edit of it; `--out results/`
  /// refreshes it deliberately. out/ is in .gitignore.
  std::filesystem::path out_dir = "out/table";
  /// Where the learned rows' checkpoints are (<method>/seed<S>/policy.ckpt) and the learning curves
  /// are read from; empty: the bundled baselines/ (data_path).
  std::filesystem::path baselines_dir;
  /// Base name of the files; empty: "table" for all rows, the row set's name ("model_based") for a
  /// set, "table_custom" for a list of rows.
  std::string name;
  /// Continue the table already in out_dir (its table_run.json must match this config); finished
  /// episodes of every row's runs are kept.
  bool resume = false;
  /// Replace the table already in out_dir (its table_run.json, table files and the row runs it
  /// evaluates). Without it (or resume), a folder that holds a table is refused.
  bool overwrite = false;
  /// Run only this shard of the table's episode list (all rows x suites x routes x repeats, in
  /// that order; episode k: shard k mod N). Merge the shards' folders with merge_tables.
  Shard shard;
  /// Polled between and during episodes; nullptr: run to the end.
  StopRequest* stop = nullptr;
};

struct TableResult {
  std::string markdown;
  nlohmann::json json;
  std::string files_written;
  int failed_rows = 0;
  bool partial = false;  ///< stopped early; no table file was written
  int episodes_done = 0;
  int episodes_expected = 0;
  bool secondary_rank = false;  ///< an MPI rank other than 0: rank 0 wrote the files
};

/// What a study over generated rows (`offroad budget`, `offroad scaling`) takes for its table
/// besides the rows: the routes, the parallelism, the decision limit, and resuming.
struct GeneratedTableOptions {
  int routes = -1;  ///< first N routes of each suite (-1: all)
  int jobs = 1;
  double decision_time_limit_s = 10.0;
  bool resume = false;     ///< continue the evaluations in the study's runs folder (finished episodes are kept)
  bool overwrite = false;  ///< replace them
  StopRequest* stop = nullptr;
};

/// What such a study reports of its table's run.
struct GeneratedTableProgress {
  bool partial = false;  ///< stopped early: nothing but the evaluations was written
  int episodes_done = 0, episodes_expected = 0;
  int failed_rows = 0;
  void take(const TableResult& t) {
    partial = t.partial, episodes_done = t.episodes_done, episodes_expected = t.episodes_expected;
    failed_rows = t.failed_rows;
  }
};

/// Writes `rows` (the format of baselines/rows.json) to <out_dir>/<name>_rows.json and runs them,
/// then the bundled rows `extra_rows`, each on every suite, as the table <name>_table in out_dir.
TableResult run_generated_table(const GeneratedTableOptions& options, const nlohmann::json& rows,
                                const std::vector<std::string>& extra_rows, const std::vector<std::string>& suites,
                                const std::filesystem::path& out_dir, const std::string& name,
                                const ControllerRegistry& registry);

/// The rows a table of this config evaluates: baselines/rows.json plus config.rows_file, selected
/// by config.rows (harness/table_rows.h). Throws InputError naming the file, field or row.
std::vector<TableRow> table_rows(const TableConfig& config);
/// config.baselines_dir, or the bundled baselines/ when it is empty.
std::filesystem::path table_baselines(const TableConfig& config);

/// Evaluates every selected row on every suite (but the large view's suites only for the rows of
/// config.large_rows; a row's json lists its "suites") (a learned row once per seed: its metrics pool the
/// seeds' episodes, its "seeds" entry gives each seed's means and their mean and std). A row that fails (unknown controller, an exception)
/// is reported in the table and the other rows still run. A finished run that is not a shard then
/// draws routes_<suite>.png per suite (not for the large view's suites: 100 panels each) and learning_curves.png (from data_path("baselines")) into
/// out_dir; a picture that cannot be drawn is a warning on stderr, not a failure.
TableResult run_table(const TableConfig& config, const ControllerRegistry& registry);

/// Combines the output folders of a table's shards into `out` as one run: every row's runs
/// (merge_evaluations), the table files and the pictures (as run_table draws them). Throws InputError naming the folder and field when the
/// shards come from different tables, or the episodes that are missing or recorded twice.
TableResult merge_tables(const std::filesystem::path& out, const std::vector<std::filesystem::path>& shard_dirs);

}  // namespace offroad
