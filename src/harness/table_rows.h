// The comparison table's rows: baselines/rows.json (or a rows file of the same format) read and
// checked, the rows a selector picks, and the evaluation runs of a row (a learned row: one per seed,
// each with its checkpoint under the baselines folder).
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace offroad {

struct TableRow {
  std::string name;
  std::string label;
  std::string controller;
  nlohmann::json config = nlohmann::json::object();
  std::vector<std::string> sets;
  nlohmann::json paper;  ///< {"table", "planner", "controller"} or null
  /// A row of a learned method: the training method (`offroad train METHOD`) whose checkpoints
  /// <baselines>/<method>/seed<S>/policy.ckpt the row evaluates, one run per seed, the checkpoint
  /// given to the controller as config[checkpoint_key]. Empty: the row needs no checkpoint.
  std::string method;
  std::vector<uint64_t> seeds;               ///< with a method: the seeds to evaluate (default {0})
  std::string checkpoint_key = "checkpoint"; ///< the controller parameter that takes the file
  /// The folder under <baselines> that holds the seeds (default: the method's name); an ablation of
  /// a method gets its own, e.g. "tadpo-res".
  std::string folder;
  /// With a method: explicit checkpoint files by seed (the rows file's "checkpoints": {"<seed>":
  /// "file"}, a relative file taken from the rows file's folder), instead of
  /// <baselines>/<folder>/seed<S>/policy.ckpt; the seeds are then its keys. What `offroad scaling`
  /// generates to evaluate a run's kept checkpoints. Empty: the baselines folder's.
  std::map<uint64_t, std::filesystem::path> checkpoints;
  /// `offroad train` options of the row's training (--retrain): {"student_base": "none|pid",
  /// "student_sensor": "depth|height_patch", "student_guidance": "sparse|dense", "teacher_base":
  /// "none|pid"}; empty: the profile's.
  std::string student_base, student_sensor, student_guidance, teacher_base;
};

/// One evaluation run of a row: a row without a method has one; a learned row has one per seed.
struct TableRowRun {
  std::string folder;   ///< under runs/<row>/: "" (no method) or "seed<S>"
  nlohmann::json config;
  std::optional<uint64_t> seed;
};

/// A row's runs, its checkpoints taken from `baselines` (the bundled baselines/ by default).
std::vector<TableRowRun> table_row_runs(const TableRow& row, const std::filesystem::path& baselines);
/// The checkpoint of a seed: <baselines>/<folder>/seed<S>/policy.ckpt.
std::filesystem::path table_checkpoint(const std::filesystem::path& baselines, const std::string& folder, uint64_t seed);
/// A learned row's folder under <baselines>: TableRow::folder, or the method's name.
std::string table_row_folder(const TableRow& row);

/// Loads baselines/rows.json. Throws InputError naming the file and field.
std::vector<TableRow> load_table_rows();
/// Loads a rows file in the format of baselines/rows.json (e.g. a plugin author's own rows).
std::vector<TableRow> load_table_rows(const std::filesystem::path& file);
/// Selects rows by "all", a set name ("model-based", ...), or a comma-separated list of row names.
std::vector<TableRow> select_rows(const std::vector<TableRow>& rows, const std::string& selector);

/// The bundled rows (baselines/rows.json) followed by those of `rows_file` (none if empty). Throws
/// InputError naming the file when an extra row has the name of a bundled one.
std::vector<TableRow> all_table_rows(const std::filesystem::path& rows_file);
/// What identifies a row in a table run's identity (table_run.json): what it evaluates and, for a
/// learned row, its seeds, checkpoint folder and training options.
nlohmann::json table_row_identity(const TableRow& row);
/// The base name of a table's files when none is given: "table" for all rows (`selector` empty or
/// "all"), the row set's name for a set ("model-based" -> "model_based"), "table_custom" for a list of rows.
std::string default_table_name(const std::vector<TableRow>& all_rows, const std::string& selector);

}  // namespace offroad
