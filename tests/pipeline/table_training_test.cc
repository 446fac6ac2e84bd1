// What `offroad table --retrain` trains and in which order, what --profile means for a table run,
// and how a failed training is reported; the learned rows' seeds in baselines/rows.json and their
// validation.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "../input_error_of.h"
#include "../temp_dir.h"
#include "harness/table.h"
#include "pipeline/table_training.h"
#include "offroad/error.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;
using test::input_error_of;

void touch(const fs::path& file) {
  fs::create_directories(file.parent_path());
  std::ofstream(file) << "x";
}

std::vector<std::string> names(const std::vector<TrainingJob>& jobs) {
  std::vector<std::string> out;
  for (const auto& j : jobs) out.push_back(j.method + "/" + std::to_string(j.seed));
  return out;
}

TEST(TableTraining, PlansTheTeacherFirstAndOnlyWhatIsMissing) {
  const fs::path baselines = test::temp_dir("table_training/plan");
  // rows of the bundled kinds, one seed each (the bundled rows' seed lists change as seeds are trained)
  std::ofstream(baselines / "kinds.json") << R"({"rows": [
      {"name": "ppo", "controller": "ppo", "method": "ppo"},
      {"name": "tadpo", "controller": "tadpo", "method": "tadpo"},
      {"name": "rl", "controller": "rlmppi-d+pid", "config": {"prior": "teacher"}, "method": "teacher",
       "checkpoint_key": "prior_checkpoint"},
      {"name": "planner", "controller": "mppi-d+pid"}]})";
  const auto rows = load_table_rows(baselines / "kinds.json");
  EXPECT_EQ(names(plan_table_training(rows, baselines, Retrain::none)), std::vector<std::string>{});
  const auto all = plan_table_training(rows, baselines, Retrain::missing);
  // rlmppi-d+pid reads the teacher's checkpoint; tadpo learns from it; ppo does not
  ASSERT_EQ(names(all), (std::vector<std::string>{"teacher/0", "tadpo/0", "ppo/0"}));
  EXPECT_EQ(all[0].out, baselines / "teacher" / "seed0");
  EXPECT_TRUE(all[0].teacher.empty());
  EXPECT_EQ(all[1].teacher, baselines / "teacher" / "seed0" / "policy.ckpt");
  EXPECT_TRUE(all[2].teacher.empty());

  // a checkpoint without its run.json is an interrupted training: still missing
  touch(baselines / "teacher" / "seed0" / "policy.ckpt");
  EXPECT_EQ(names(plan_table_training(rows, baselines, Retrain::missing)).front(), "teacher/0");
  touch(baselines / "teacher" / "seed0" / "run.json");
  EXPECT_EQ(names(plan_table_training(rows, baselines, Retrain::missing)), (std::vector<std::string>{"tadpo/0", "ppo/0"}));
  EXPECT_EQ(names(plan_table_training(rows, baselines, Retrain::all)).size(), 3u);

  // every seed of a learned row, and the teacher a student needs even when its row is not selected
  const fs::path file = baselines / "rows.json";
  std::ofstream(file) << R"({"rows": [{"name": "d3", "controller": "dagger", "method": "dagger", "seeds": [2, 0, 1]}]})";
  const auto seeds = plan_table_training(load_table_rows(file), baselines / "empty", Retrain::missing);
  EXPECT_EQ(names(seeds), (std::vector<std::string>{"teacher/0", "dagger/0", "dagger/1", "dagger/2"}));

  // an ablation: the same method in its own folder with its own train options
  std::ofstream(file) << R"({"rows": [
      {"name": "t", "controller": "tadpo", "method": "tadpo"},
      {"name": "t-res", "controller": "tadpo", "method": "tadpo", "folder": "tadpo-res", "train": {"student_base": "pid"}}]})";
  const auto ablation = plan_table_training(load_table_rows(file), baselines / "empty", Retrain::missing);
  ASSERT_EQ(names(ablation), (std::vector<std::string>{"teacher/0", "tadpo/0", "tadpo/0"}));
  EXPECT_EQ(ablation[1].out, baselines / "empty" / "tadpo" / "seed0");
  EXPECT_EQ(ablation[1].student_base, "");
  EXPECT_EQ(ablation[2].out, baselines / "empty" / "tadpo-res" / "seed0");
  EXPECT_EQ(ablation[2].student_base, "pid");
  EXPECT_EQ(table_row_runs(load_table_rows(file)[1], "/b")[0].config["checkpoint"], "/b/tadpo-res/seed0/policy.ckpt");
  // two rows that would train one folder differently
  std::ofstream(file) << R"({"rows": [
      {"name": "a", "controller": "tadpo", "method": "tadpo"},
      {"name": "b", "controller": "tadpo", "method": "tadpo", "train": {"student_base": "pid"}}]})";
  const std::string clash = input_error_of([&] { plan_table_training(load_table_rows(file), baselines, Retrain::missing); });
  EXPECT_NE(clash.find("share the checkpoint folder \"tadpo\""), std::string::npos) << clash;
}

TEST(TableTraining, ARowOfAMethodTrainCannotTrainIsNamed) {
  const fs::path dir = test::temp_dir("table_training/rows");
  std::ofstream(dir / "rows.json") << R"({"rows": [{"name": "mine", "controller": "ppo", "method": "nosuch"}]})";
  const std::string unknown =
      input_error_of([&] { plan_table_training(load_table_rows(dir / "rows.json"), dir, Retrain::missing); });
  EXPECT_NE(unknown.find("row \"mine\": method \"nosuch\""), std::string::npos) << unknown;
}

// A failed training is reported and the others still run; a student whose teacher failed is not
// started (its error says why).
TEST(TableTraining, AFailedRunIsReportedAndTheRestStillRun) {
  const fs::path dir = test::temp_dir("table_training/fail");
  touch(dir / "file");
  const fs::path teacher_out = dir / "file" / "teacher" / "seed0";  // under a regular file: cannot be created
  const auto job = [](std::string method, fs::path out, fs::path teacher) {
    TrainingJob j;
    j.method = std::move(method);
    j.out = std::move(out);
    j.teacher = std::move(teacher);
    return j;
  };
  const std::vector<TrainingJob> jobs = {
      job("teacher", teacher_out, {}),
      job("tadpo", dir / "tadpo" / "seed0", teacher_out / "policy.ckpt"),
      job("bc", dir / "bc" / "seed0", dir / "nonexistent" / "policy.ckpt"),
  };
  std::ostringstream log;
  const TableTrainingResult r = run_table_training(jobs, "quick", log);
  EXPECT_EQ(r.trained, 0);
  ASSERT_EQ(r.failures.size(), 3u) << log.str();
  EXPECT_EQ(r.failures[0].rfind("teacher seed 0: ", 0), 0u) << r.failures[0];
  EXPECT_NE(r.failures[1].find("not started, its teacher"), std::string::npos) << r.failures[1];
  EXPECT_NE(r.failures[2].find((dir / "nonexistent" / "policy.ckpt").string()), std::string::npos) << r.failures[2];
  EXPECT_NE(log.str().find("[train 3/3] FAILED: bc seed 0"), std::string::npos) << log.str();
  EXPECT_NE(input_error_of([&] { run_table_training(jobs, "huge", log); }).find("huge"), std::string::npos);
}

TEST(TableTraining, TheQuickProfileTrainsIntoTheOutputFolderOnOneRouteUnlessTold) {
  TableConfig config;
  config.out_dir = "some/out";
  Retrain mode = Retrain::none;
  apply_table_profile("full", false, config, mode);
  EXPECT_EQ(mode, Retrain::none);
  EXPECT_EQ(config.routes, -1);
  EXPECT_TRUE(config.baselines_dir.empty());

  apply_table_profile("quick", false, config, mode);
  EXPECT_EQ(mode, Retrain::missing);
  EXPECT_EQ(config.routes, 1);
  EXPECT_EQ(config.baselines_dir, fs::path("some/out") / "baselines");

  // what the command line gave stays: --routes, --baselines, --retrain all
  TableConfig given;
  given.routes = 3;
  given.baselines_dir = "mine";
  Retrain all = Retrain::all;
  apply_table_profile("quick", true, given, all);
  EXPECT_EQ(all, Retrain::all);
  EXPECT_EQ(given.routes, 3);
  EXPECT_EQ(given.baselines_dir, fs::path("mine"));

  EXPECT_NE(input_error_of([&] { apply_table_profile("huge", false, config, mode); }).find("\"huge\""), std::string::npos);
}

TEST(TableTraining, ATrainingStepRefusesAShardAndSkipsWhenNothingIsMissing) {
  const fs::path dir = test::temp_dir("table_training/step");
  std::ofstream(dir / "rows.json") << R"({"rows": [{"name": "mine", "controller": "ppo", "method": "ppo"}]})";
  TableConfig config;
  config.rows_file = dir / "rows.json";
  config.rows = "mine";
  config.baselines_dir = dir / "baselines";
  config.shard = parse_shard("1/2");
  std::ostringstream log;
  EXPECT_NE(input_error_of([&] { train_table_rows(config, Retrain::missing, "quick", log); }).find("--retrain with --shard"),
            std::string::npos);
  // nothing to train: the shard runs, and no training is started
  const TableTrainingResult none = train_table_rows(config, Retrain::none, "quick", log);
  EXPECT_EQ(none.trained, 0);
  EXPECT_TRUE(none.failures.empty());
  EXPECT_TRUE(log.str().empty());
}

}  // namespace
}  // namespace offroad
