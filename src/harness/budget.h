// `offroad budget`: success against compute (issue 17, item 6). The dense planners' rows
// (MPPI-d+PID, CEM-d+PID, RL+MPPI-d+PID) at fractions of the dense budget (1/256 to 1, their
// `dense_budget` parameter) and the learned students (bundled seed 0) on one suite, evaluated as a
// comparison table of generated rows (harness/table.h: the same run store, resume and intervals),
// then reported as success rate against measured time per decision: <out>.{md,csv,png}.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "harness/metrics.h"
#include "harness/table.h"
#include "offroad/registry.h"

namespace offroad {

struct BudgetConfig : GeneratedTableOptions {
  std::string suite = "hybrid-test";
  /// Rows of baselines/rows.json whose controller plans with a dense planner (`dense_budget`).
  std::vector<std::string> planners = {"mppi-d+pid", "cem-d+pid", "rlmppi-d+pid"};
  /// log2 of the fractions of each planner's default dense budget: 1/256, 1/64, 1/16, 1/4, 1.
  std::vector<int> log2_fractions = {-8, -6, -4, -2, 0};
  /// Learned rows of baselines/rows.json, each evaluated with its checkpoint of `student_seed`.
  std::vector<std::string> students = {"tadpo", "dagger", "ppo"};
  uint64_t student_seed = 0;
  /// The files' prefix: <out>.md, <out>.csv, <out>.png; the evaluations go to <out>-runs/ (a table
  /// folder, harness/table.h).
  std::filesystem::path out = "out/budget";
};

/// One point of the figure: a planner at one budget, or a student.
struct BudgetPoint {
  std::string row;        ///< the generated table row, e.g. "mppi-d+pid@1/16" is "mppi-d+pid-b1_16"
  std::string method;     ///< the bundled row it comes from ("mppi-d+pid", "tadpo")
  std::string label;
  bool planner = false;
  int log2_fraction = 0;  ///< planners: of the dense budget
  long long dense_budget = 0;  ///< planners: model steps per plan
  Estimate success, time_per_decision_ms, completion;
  int episodes = 0;
};

struct BudgetResult : GeneratedTableProgress {
  std::vector<BudgetPoint> points;  ///< planners by method and budget, then the students
  std::string markdown;
  std::string files_written;
};

/// The generated rows (the format of baselines/rows.json): each planner row of `config` at each
/// budget, its config plus {"dense_budget": round(default * 2^log2)}, and each student at its seed.
/// The default budget is the controller's declared `dense_budget`. Throws InputError naming an
/// unknown row, a planner row without a dense budget or a student row without a method.
nlohmann::json budget_rows(const BudgetConfig& config, const ControllerRegistry& registry);

/// Evaluates the rows (run_table into <out>-runs/), then writes <out>.md, <out>.csv and <out>.png.
/// Validates the config before any episode runs.
BudgetResult run_budget(const BudgetConfig& config, const ControllerRegistry& registry);

/// The figure: success rate (with its interval) against time per decision (log scale), a line per
/// planner through its budgets (each point labelled with its fraction), a marker per student.
/// Throws InputError when there are no points.
void write_budget_figure(const std::vector<BudgetPoint>& points, const std::string& title,
                         const std::filesystem::path& file);

}  // namespace offroad
