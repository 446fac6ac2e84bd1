// The paper's Table 3 rows in the bundled table: Guided Policy Search (`gps`), TD-MPC on MPPI-s
// waypoints (`tdmpc`) and TD-MPC-d + PID (`tdmpc-d+pid`) are rows of baselines/rows.json beside the
// paper's numbers, and each drives from its committed full-profile checkpoint.
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "../planning/planning_test_terrains.h"
#include "core/json_reader.h"
#include "core/paths.h"
#include "harness/episode.h"
#include "harness/table_report.h"
#include "harness/table_rows.h"
#include "learning/learned_controllers.h"
#include "nn/checkpoint.h"
#include "offroad/registry.h"
#include "sim/outcomes.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;

struct Table3Row {
  std::string name, method, paper_controller;
  double paper_hybrid_cp;  ///< the paper's hybrid completion (Table 3), a check that the reference resolves
};

const Table3Row kRows[] = {{"gps", "gps", "Guided Policy Search", 0.47},
                           {"tdmpc", "tdmpc", "TD-MPC", 0.43},
                           {"tdmpc-d+pid", "tdmpc", "PID", 0.28}};

TEST(Table3Rows, AreBundledRowsWithThePapersNumbersAndCommittedCheckpoints) {
  const std::vector<TableRow> rows = load_table_rows();
  const nlohmann::json paper = JsonDocument::load(data_path("baselines/paper_tables.json")).json();
  for (const Table3Row& expected : kRows) {
    SCOPED_TRACE(expected.name);
    const std::vector<TableRow> selected = select_rows(rows, expected.name);
    ASSERT_EQ(selected.size(), 1u);
    const TableRow& row = selected[0];
    EXPECT_EQ(row.method, expected.method);
    EXPECT_EQ(row.controller, expected.name);
    EXPECT_EQ(row.paper["table"], "table3_additional");
    EXPECT_EQ(row.paper["controller"], expected.paper_controller);
    const nlohmann::json numbers = paper_numbers(paper, row.paper);
    ASSERT_FALSE(numbers.is_null()) << row.paper.dump();
    EXPECT_EQ(numbers["hybrid"]["sr"], 0.0);
    EXPECT_EQ(numbers["hybrid"]["cp"], expected.paper_hybrid_cp);
    const std::vector<TableRowRun> runs = table_row_runs(row, data_path("baselines"));
    ASSERT_EQ(runs.size(), 1u);
    const fs::path checkpoint = runs[0].config["checkpoint"].get<std::string>();
    EXPECT_EQ(checkpoint, data_path("baselines") / expected.method / "seed0" / "policy.ckpt");
    ASSERT_TRUE(fs::exists(checkpoint)) << checkpoint;
    // of its own method, trained at the full profile (tens of thousands of env steps; the quick
    // profile's are a few hundred)
    const nn::CheckpointReader reader(checkpoint);
    EXPECT_EQ(reader.metadata().method, expected.method);
    EXPECT_GE(reader.metadata().steps, 50000);
  }
}

// On flat ground, 25 m straight ahead, each row's controller from its bundled checkpoint drives:
// it decides every control step without a controller error and gets well on the way to the goal.
TEST(Table3Rows, EachDrivesFromItsBundledCheckpoint) {
  auto terrain = std::make_shared<const Terrain>(offroad::testing::flat(100.0));
  const Route route = offroad::testing::straight_route("table3_flat", 25.0, 8.0);
  ControllerRegistry registry;
  learning::register_learning_controllers(registry);
  for (const Table3Row& expected : kRows) {
    SCOPED_TRACE(expected.name);
    const fs::path checkpoint = data_path("baselines") / expected.method / "seed0" / "policy.ckpt";
    const EpisodeRecord record =
        run_episode(route, terrain, registry.create(expected.name, {{"checkpoint", checkpoint.string()}}), 1);
    EXPECT_NE(record.outcome, Outcome::controller_error) << record.detail;
    EXPECT_GT(record.decisions, 10);
    EXPECT_GT(record.distance_m, 10.0) << outcome_name(record.outcome);
  }
}

}  // namespace
}  // namespace offroad
