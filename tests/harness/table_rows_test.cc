// The table's rows (harness/table_rows.h) and its report (harness/table_report.h) on their own: a
// rows file checked and added to the bundled rows, what names a table's files, a row's identity and
// runs, a cell's seeds, and the files written from a table's json.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "../input_error_of.h"
#include "../temp_dir.h"
#include "core/paths.h"
#include "harness/table_report.h"
#include "harness/table_rows.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;
using test::input_error_of;

TEST(TableRows, ARowsFileExtendsTheBundledRowsUnderNewNames) {
  const fs::path dir = test::temp_dir("table_rows/extra");
  const size_t bundled = load_table_rows().size();
  std::ofstream(dir / "mine.json") << R"({"rows": [{"name": "mine", "controller": "pid", "sets": ["own-set"]}]})";
  const auto all = all_table_rows(dir / "mine.json");
  ASSERT_EQ(all.size(), bundled + 1);
  EXPECT_EQ(all.back().name, "mine");
  EXPECT_EQ(all_table_rows("").size(), bundled);
  std::ofstream(dir / "clash.json") << R"({"rows": [{"name": "mppi-d+pid", "controller": "pid"}]})";
  EXPECT_EQ(input_error_of([&] { all_table_rows(dir / "clash.json"); }),
            (dir / "clash.json").string() +
                ": row \"mppi-d+pid\" is already a row of baselines/rows.json; choose another name");

  EXPECT_EQ(default_table_name(all, "all"), "table");
  EXPECT_EQ(default_table_name(all, ""), "table");
  EXPECT_EQ(default_table_name(all, "model-based"), "model_based");
  EXPECT_EQ(default_table_name(all, "own-set"), "own_set");
  EXPECT_EQ(default_table_name(all, "mine,pid"), "table_custom");
}

TEST(TableRows, ARowsFileIsCheckedAndALearnedRowRunsEachOfItsSeeds) {
  const fs::path dir = test::temp_dir("table_rows/checked");
  const auto load = [&](const std::string& text) {
    std::ofstream(dir / "rows.json") << text;
    return input_error_of([&] { load_table_rows(dir / "rows.json"); });
  };
  EXPECT_NE(load(R"({"rows": [{"name": "a", "controller": "pid", "seeds": [0]}]})").find("seeds without a method"),
            std::string::npos);
  EXPECT_NE(load(R"({"rows": [{"name": "a", "controller": "ppo", "method": "ppo", "seeds": [0, 0]}]})").find("listed twice"),
            std::string::npos);
  EXPECT_NE(load(R"({"rows": [{"name": "a", "controller": "ppo", "method": "ppo", "seeds": []}]})").find("at least one"),
            std::string::npos);
  EXPECT_NE(load(R"({"rows": [{"name": "a", "controller": "ppo", "method": "ppo", "folder": "../x"}]})").find("folder"),
            std::string::npos);
  EXPECT_NE(load(R"({"rows": [{"name": "a", "controller": "ppo", "method": "ppo", "train": {"student_base": "mlp"}}]})")
                .find("student_base"),
            std::string::npos);
  EXPECT_NE(load(R"({"rows": [{"name": "a", "controller": "ppo", "method": "ppo", "train": {"lr": 1}}]})").find("lr"),
            std::string::npos);
  const std::string sets =
      load(R"({"rows": [{"name": "a", "controller": "ppo", "method": "ppo", "config": {"checkpoint": "x"}}]})");
  EXPECT_NE(sets.find("rows.json"), std::string::npos) << sets;
  EXPECT_NE(sets.find("\"checkpoint\""), std::string::npos) << sets;
  // a learned row's runs: one per seed, each reading its own checkpoint
  const auto row = select_rows(load_table_rows(), "tadpo").front();
  const auto runs = table_row_runs(row, "/b");
  ASSERT_EQ(runs.size(), row.seeds.size());
  EXPECT_EQ(runs[0].folder, "seed" + std::to_string(row.seeds[0]));
  EXPECT_EQ(runs[0].config["checkpoint"], "/b/tadpo/seed" + std::to_string(row.seeds[0]) + "/policy.ckpt");
  const auto planner = table_row_runs(select_rows(load_table_rows(), "mppi-d+pid").front(), "/b");
  ASSERT_EQ(planner.size(), 1u);
  EXPECT_EQ(planner[0].folder, "");
  EXPECT_FALSE(planner[0].seed.has_value());
  const auto prior = table_row_runs(select_rows(load_table_rows(), "rlmppi-d+pid").front(), "/b");
  EXPECT_EQ(prior[0].config["prior_checkpoint"], "/b/teacher/seed0/policy.ckpt");
}

TEST(TableRows, ALearnedRowRunsOncePerSeedWithItsCheckpoint) {
  const fs::path dir = test::temp_dir("table_rows/learned");
  std::ofstream(dir / "rows.json") << R"({"rows": [
      {"name": "res", "controller": "tadpo", "method": "tadpo", "seeds": [2, 0], "folder": "tadpo-res",
       "train": {"student_base": "pid"}},
      {"name": "plain", "controller": "pid", "config": {"tracker_lookahead": 4}}]})";
  const auto rows = load_table_rows(dir / "rows.json");
  const auto runs = table_row_runs(rows[0], "base");
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0].folder, "seed2");
  EXPECT_EQ(runs[0].config["checkpoint"], (fs::path("base") / "tadpo-res" / "seed2" / "policy.ckpt").string());
  EXPECT_EQ(*runs[1].seed, 0u);
  const auto plain = table_row_runs(rows[1], "base");
  ASSERT_EQ(plain.size(), 1u);
  EXPECT_EQ(plain[0].folder, "");
  EXPECT_FALSE(plain[0].seed);

  const nlohmann::json learned = table_row_identity(rows[0]);
  EXPECT_EQ(learned["seeds"], nlohmann::json::array({2, 0}));
  EXPECT_EQ(learned["folder"], "tadpo-res");
  EXPECT_EQ(learned["student_base"], "pid");
  EXPECT_FALSE(learned.contains("teacher_base"));
  EXPECT_EQ(table_row_identity(rows[1]),
            (nlohmann::json{{"name", "plain"}, {"controller", "pid"}, {"config", {{"tracker_lookahead", 4}}}}));
}

// "checkpoints" names each seed's file (what `offroad scaling` generates): relative files are
// taken from the rows file's folder, the seeds are the keys, and bad entries are named.
TEST(TableRows, ALearnedRowMayNameEachSeedsCheckpoint) {
  const fs::path dir = test::temp_dir("table_rows/explicit");
  std::ofstream(dir / "rows.json") << R"({"rows": [
      {"name": "at", "controller": "ppo", "method": "ppo",
       "checkpoints": {"10": "../runs/s10/checkpoints/policy-500.ckpt", "2": "/abs/policy.ckpt"}}]})";
  const auto rows = load_table_rows(dir / "rows.json");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].seeds, (std::vector<uint64_t>{2, 10})) << "the seeds are the keys, in numeric order";
  const auto runs = table_row_runs(rows[0], "/ignored");
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0].folder, "seed2");
  EXPECT_EQ(runs[0].config["checkpoint"], "/abs/policy.ckpt");
  EXPECT_EQ(runs[1].config["checkpoint"], (dir / "../runs/s10/checkpoints/policy-500.ckpt").string());
  EXPECT_EQ(table_row_identity(rows[0])["checkpoints"]["10"], (dir / "../runs/s10/checkpoints/policy-500.ckpt").generic_string());

  const auto load = [&](const std::string& text) {
    std::ofstream(dir / "bad.json") << text;
    return input_error_of([&] { load_table_rows(dir / "bad.json"); });
  };
  EXPECT_NE(load(R"({"rows": [{"name": "a", "controller": "pid", "checkpoints": {"0": "x.ckpt"}}]})")
                .find("checkpoints without a method"),
            std::string::npos);
  EXPECT_NE(load(R"({"rows": [{"name": "a", "controller": "ppo", "method": "ppo", "seeds": [0], "checkpoints": {"0": "x"}}]})")
                .find("not both"),
            std::string::npos);
  const std::string key = load(R"({"rows": [{"name": "a", "controller": "ppo", "method": "ppo", "checkpoints": {"s1": "x"}}]})");
  EXPECT_NE(key.find("\"s1\" is no seed"), std::string::npos) << key;
  EXPECT_NE(load(R"({"rows": [{"name": "a", "controller": "ppo", "method": "ppo", "checkpoints": {}}]})").find("at least one"),
            std::string::npos);
}

EpisodeRecord finished(const std::string& route, bool success, Outcome failure = Outcome::timeout) {
  EpisodeRecord r;
  r.route = route;
  r.outcome = success ? Outcome::success : failure;
  r.completion = success ? 1.0 : 0.5;
  r.detail = success ? "" : "it broke";
  return r;
}

TEST(TableReport, ACellPoolsItsRunsAndSpreadsTheSeeds) {
  const std::vector<TableRowRun> seeds = {{"seed0", nullptr, 0}, {"seed1", nullptr, 1}};
  const nlohmann::json cell =
      table_cell_json(seeds, {{finished("a", true), finished("b", true)}, {finished("a", true), finished("b", false)}});
  EXPECT_EQ(cell["episodes"], 4);
  EXPECT_DOUBLE_EQ(cell["success_rate"]["mean"].get<double>(), 0.75);
  EXPECT_EQ(cell["seeds"]["seed"], nlohmann::json::array({0, 1}));
  EXPECT_EQ(cell["seeds"]["success_rate"]["per_seed"], nlohmann::json::array({1.0, 0.5}));
  EXPECT_DOUBLE_EQ(cell["seeds"]["success_rate"]["std"].get<double>(), std::sqrt(0.125));
  // a row without seeds has no spread
  EXPECT_FALSE(table_cell_json({{"", nullptr, std::nullopt}}, {{finished("a", true)}}).contains("seeds"));

  EXPECT_EQ(unusable_row_reason({}), "");
  EXPECT_EQ(unusable_row_reason({finished("a", false, Outcome::controller_error), finished("b", false)}), "");
  EXPECT_EQ(unusable_row_reason({finished("a", false, Outcome::controller_error)}),
            "every episode ended as controller_error (a: it broke)");

  const nlohmann::json paper = {{"t1", {{{"planner", "p"}, {"controller", "c"}, {"hybrid", {{"sr", 0.5}}}}}}};
  EXPECT_EQ(paper_numbers(paper, {{"table", "t1"}, {"planner", "p"}, {"controller", "c"}})["hybrid"]["sr"], 0.5);
  EXPECT_TRUE(paper_numbers(paper, {{"table", "t1"}, {"planner", "p"}, {"controller", "x"}}).is_null());
  EXPECT_TRUE(paper_numbers(paper, nullptr).is_null());
}

TEST(TableReport, TheFilesAreWrittenFromTheTablesJson) {
  const fs::path dir = test::temp_dir("table_report/files");
  const nlohmann::json cell = table_cell_json({{"", nullptr, std::nullopt}}, {{finished("a", true), finished("b", false)}});
  const nlohmann::json table = {
      {"run", {{"git_revision", "abc"}, {"date", "today"}, {"machine", "here"}, {"command", "offroad table"}}},
      {"repeats", 1},
      {"suites", {"hybrid", "slopes"}},
      {"rows",
       {{{"name", "r"}, {"label", "Row"}, {"controller", "pid"}, {"paper", {{"hybrid", {{"sr", 0.25}, {"cp", 0.5}, {"ms", 2.0}}}}},
         {"categories", {{"hybrid", cell}}}},
        {{"name", "bad"}, {"label", "Bad"}, {"controller", "x"}, {"paper", nullptr}, {"categories", nlohmann::json::object()},
         {"error", "no \"such\" controller, here"}}}}};
  const std::string md = write_table_files(table, dir / "t");
  EXPECT_EQ(read_file(dir / "t.md"), md);
  EXPECT_NE(md.find("| Row | - | 0.50 [0."), std::string::npos) << md;
  EXPECT_NE(md.find("(0.25)"), std::string::npos) << md;
  EXPECT_NE(md.find("| Bad | - | - | - | - | - | - | - | - |"), std::string::npos) << md;
  EXPECT_NE(md.find("**bad failed**: no \"such\" controller, here"), std::string::npos) << md;
  EXPECT_EQ(nlohmann::json::parse(read_file(dir / "t.json")), table);
  const std::string csv = read_file(dir / "t.csv");
  EXPECT_NE(csv.find("\nr,pid,hybrid,0,2,0.5,"), std::string::npos) << csv;
  EXPECT_NE(csv.find("\nr,pid,slopes,0,0,"), std::string::npos) << csv;
  // a failed row's error is the last column, quoted as CSV quotes (a comma and quotes inside)
  EXPECT_NE(csv.find(",\"no \"\"such\"\" controller, here\"\n"), std::string::npos) << csv;
  // every line has the header's number of fields (a quoted field counted as one)
  const auto fields = [](const std::string& line) {
    int n = 1;
    bool quoted = false;
    for (const char c : line) {
      if (c == '"') quoted = !quoted;
      if (c == ',' && !quoted) ++n;
    }
    return n;
  };
  std::istringstream lines(csv);
  std::string header, line;
  std::getline(lines, header);
  EXPECT_TRUE(header.ends_with(",error")) << header;
  int count = 0;
  while (std::getline(lines, line)) {
    EXPECT_EQ(fields(line), fields(header)) << line;
    ++count;
  }
  EXPECT_EQ(count, 4);  // two rows x two suites
}

}  // namespace
}  // namespace offroad
