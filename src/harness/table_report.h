// The comparison table's report: a row's cells from its runs' records (metrics pooled over the
// runs, and a learned row's spread across seeds), the paper's numbers beside them, and the table
// written from its json as OUT/<name>.{md,json,csv}.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "harness/episode.h"
#include "harness/table_rows.h"

namespace offroad {

/// The paper's numbers for a row (`ref`: its {"table", "planner", "controller"}, or null) in
/// baselines/paper_tables.json's `paper_tables`, or null.
nlohmann::json paper_numbers(const nlohmann::json& paper_tables, const nlohmann::json& ref);

/// Why a row's records are no result, or "" when they are: a row whose every episode ended as
/// controller_error did not run at all (a missing checkpoint, a controller that throws on every
/// call), and its zeros would read as measured results, so the table reports it as failed instead,
/// with the first episode's message.
std::string unusable_row_reason(const std::vector<EpisodeRecord>& records);

/// One (row, suite) cell's json: the metrics of every episode of the row's runs pooled (for a
/// learned row, routes x seeds: the 95% intervals are over all of them) and, for a learned row, the
/// per-seed means with their mean and sample std across seeds. `per_run[v]` are runs[v]'s records.
nlohmann::json table_cell_json(const std::vector<TableRowRun>& runs,
                               const std::vector<std::vector<EpisodeRecord>>& per_run);

/// The table's markdown and csv from its json (run_table's TableResult::json); writes
/// <base>.{md,json,csv} atomically and returns the markdown.
std::string write_table_files(const nlohmann::json& table, const std::filesystem::path& base);

}  // namespace offroad
