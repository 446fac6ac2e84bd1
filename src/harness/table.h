// `offroad table`: rows (baselines/rows.json) x the three test suites -> results/<name>.{md,json,csv},
// with the paper's numbers (baselines/paper_tables.json) beside ours.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "offroad/registry.h"

namespace offroad {

struct TableRow {
  std::string name;
  std::string label;
  std::string controller;
  nlohmann::json config = nlohmann::json::object();
  std::vector<std::string> sets;
  nlohmann::json paper;  ///< {"table", "planner", "controller"} or null
};

/// Loads baselines/rows.json. Throws InputError naming the file and field.
std::vector<TableRow> load_table_rows();
/// Loads a rows file in the format of baselines/rows.json (e.g. a plugin author's own rows).
std::vector<TableRow> load_table_rows(const std::filesystem::path& file);
/// Selects rows by "all", a set name ("model-based", ...), or a comma-separated list of row names.
std::vector<TableRow> select_rows(const std::vector<TableRow>& rows, const std::string& selector);

struct TableConfig {
  std::string rows = "all";
  /// Optional extra rows file (format of baselines/rows.json), appended to the bundled rows; row
  /// names must stay unique across both.
  std::filesystem::path rows_file;
  std::vector<std::string> suites = {"slopes", "obstacles", "hybrid"};
  int repeats = 1;
  int routes = -1;
  uint64_t seed = 0;
  int jobs = 2;
  std::filesystem::path out_dir = "results";
  /// Base name of the files; empty: "table" for all rows, the row set's name ("model_based") for a
  /// set, "table_custom" for a list of rows.
  std::string name;
};

struct TableResult {
  std::string markdown;
  nlohmann::json json;
  std::string files_written;
  int failed_rows = 0;
};

/// Evaluates every selected row on every suite. A row that fails (unknown controller, an exception)
/// is reported in the table and the other rows still run.
TableResult run_table(const TableConfig& config, const ControllerRegistry& registry);

}  // namespace offroad
