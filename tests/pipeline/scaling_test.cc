// `offroad scaling` (pipeline/scaling.h): the plateau rule and the training hours worked by hand,
// a run's checkpoints read from its folder, and a small run on a short suite - one generated row
// per step count pooling the seeds that kept it, each seed's own value, the verdicts, the files,
// a resume that runs nothing - and bad input named.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "../input_error_of.h"
#include "../short_suite.h"
#include "../temp_dir.h"
#include "core/paths.h"
#include "learning/training_options.h"
#include "offroad/registry.h"
#include "pipeline/scaling.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;
using test::input_error_of;

TEST(Plateau, TheLastThirdsGainAgainstTheBestBefore) {
  using Status = PlateauVerdict::Status;
  // steps 1..6 M: the cut is at 4 M; best before 0.60 (at 3 M), best after 0.62: gain 0.02
  const PlateauVerdict flat = plateau_verdict({{1, 0.30}, {2, 0.50}, {3, 0.60}, {4, 0.55}, {5, 0.62}, {6, 0.61}}, 0.03);
  EXPECT_EQ(flat.status, Status::plateau);
  EXPECT_NEAR(flat.gain, 0.02, 1e-12);
  EXPECT_EQ(flat.best_steps, 5);
  EXPECT_DOUBLE_EQ(flat.best_success, 0.62);
  // still rising: 0.70 after against 0.60 before
  const PlateauVerdict rising = plateau_verdict({{1, 0.30}, {2, 0.50}, {3, 0.60}, {4, 0.58}, {5, 0.66}, {6, 0.70}}, 0.03);
  EXPECT_EQ(rising.status, Status::improving);
  EXPECT_NEAR(rising.gain, 0.10, 1e-12);
  EXPECT_EQ(rising.best_steps, 6);
  // a gain of exactly the threshold is a plateau; a fall is one too
  EXPECT_EQ(plateau_verdict({{3, 0.50}, {6, 0.50}, {9, 0.53}}, 0.03).status, Status::plateau);
  EXPECT_EQ(plateau_verdict({{3, 0.80}, {6, 0.50}, {9, 0.40}}, 0.03).status, Status::plateau);
  // ties choose the earliest checkpoint
  EXPECT_EQ(plateau_verdict({{3, 0.80}, {6, 0.80}, {9, 0.40}}, 0.03).best_steps, 3);
  // too few points, or none before the last third
  EXPECT_EQ(plateau_verdict({{1, 0.1}, {2, 0.9}}, 0.03).status, Status::too_short);
  EXPECT_EQ(plateau_verdict({{8, 0.1}, {9, 0.2}, {10, 0.3}}, 0.03).status, Status::too_short);
  EXPECT_EQ(plateau_verdict({}, 0.03).status, Status::too_short);
}

TEST(Scaling, TrainingHoursSumTheSegmentsOfAResumedRun) {
  const fs::path dir = test::temp_dir("scaling/hours");
  // the second segment's clock starts again at 10 s
  std::ofstream(dir / "training.csv") << "iteration,env_steps,wall_time_s\n1,100,1800\n2,200,3600\n3,300,10\n4,400,1800\n";
  const auto hours = training_hours(dir);
  ASSERT_EQ(hours.size(), 4u);
  EXPECT_DOUBLE_EQ(hours.at(100), 0.5);
  EXPECT_DOUBLE_EQ(hours.at(200), 1.0);
  EXPECT_DOUBLE_EQ(hours.at(300), (3600.0 + 10.0) / 3600.0);
  EXPECT_DOUBLE_EQ(hours.at(400), 1.5);
  EXPECT_TRUE(training_hours(dir / "none").empty());
}

// A run folder with kept checkpoints at `steps`, each a copy of a bundled PPO seed's checkpoint
// (its metadata gives the seed; the kept file's name gives the steps).
fs::path fake_run(const fs::path& dir, uint64_t seed, const std::vector<long long>& steps) {
  const fs::path run = dir / ("ppo-seed" + std::to_string(seed));
  fs::create_directories(learning::kept_checkpoint_folder(run));
  const fs::path source = data_path("baselines/ppo/seed" + std::to_string(seed) + "/policy.ckpt");
  for (long long s : steps)
    fs::copy_file(source, learning::kept_checkpoint_folder(run) / ("policy-" + std::to_string(s) + ".ckpt"),
                  fs::copy_options::overwrite_existing);
  std::ofstream(learning::kept_checkpoint_folder(run) / "notes.txt") << "not a checkpoint";
  return run;
}

TEST(Scaling, ARunsCheckpointsAreItsKeptOnesByStepsWithTheirSeed) {
  const fs::path dir = test::temp_dir("scaling/checkpoints");
  const fs::path run = fake_run(dir, 1, {2000, 500, 1000});
  const auto checkpoints = scaling_checkpoints(run);
  ASSERT_EQ(checkpoints.size(), 3u);
  EXPECT_EQ(checkpoints[0].env_steps, 500);
  EXPECT_EQ(checkpoints[2].env_steps, 2000);
  for (const auto& c : checkpoints) EXPECT_EQ(c.seed, 1u);
  // the final policy.ckpt joins them at the steps its metadata records (249 856 for the bundled PPO)
  fs::copy_file(data_path("baselines/ppo/seed1/policy.ckpt"), run / "policy.ckpt");
  const auto with_final = scaling_checkpoints(run);
  ASSERT_EQ(with_final.size(), 4u);
  EXPECT_EQ(with_final.back().file, run / "policy.ckpt");
  EXPECT_GT(with_final.back().env_steps, 2000);

  fs::create_directories(dir / "empty");
  EXPECT_NE(input_error_of([&] { scaling_checkpoints(dir / "empty"); }).find((dir / "empty").string() + " holds no checkpoint"),
            std::string::npos);
  EXPECT_NE(input_error_of([&] { scaling_checkpoints(dir / "missing"); }).find("no such run folder"), std::string::npos);
  // a corrupt kept checkpoint is named
  std::ofstream(learning::kept_checkpoint_folder(run) / "policy-3000.ckpt") << "garbage";
  EXPECT_NE(input_error_of([&] { scaling_checkpoints(run); }).find("policy-3000.ckpt"), std::string::npos);
}

TEST(Scaling, ASmallRunPoolsTheSeedsOfEachStepCountAndResumes) {
  const fs::path dir = test::temp_dir("scaling/small");
  test::ShortSuite spec;
  spec.routes = 2;
  ScalingConfig config;
  config.validation_suite = test::write_short_suite(spec, dir / "short.json").string();
  spec.name = "other";
  spec.first_length = 12.0;
  config.test_suites = {test::write_short_suite(spec, dir / "other.json").string()};
  config.references = {"pid"};
  config.runs = {{"ppo", fake_run(dir, 0, {1000, 2000, 3000})}, {"ppo", fake_run(dir, 1, {1000})}};
  config.jobs = 2;
  config.out = dir / "scaling";
  const ScalingResult result = run_scaling(config, default_registry());
  ASSERT_FALSE(result.partial);
  EXPECT_EQ(result.failed_rows, 0) << result.markdown;
  EXPECT_EQ(result.episodes_done, (2 + 1 + 1 + 1) * 2 * 2) << "2 seeds at 1000, 1 at 2000 and 3000, the reference; 2 suites x 2 routes";
  ASSERT_EQ(result.points.size(), 3u);
  const ScalingPoint& first = result.points[0];
  EXPECT_EQ(first.name, "ppo@1000");
  EXPECT_EQ(first.seeds, (std::vector<uint64_t>{0, 1}));
  ASSERT_EQ(first.seed_success.at(config.validation_suite).size(), 2u);
  EXPECT_EQ(result.points[1].seeds, (std::vector<uint64_t>{0}));
  // the same checkpoint at every step count: seed 0's value repeats, and it is its own at 1000
  const double seed0 = first.seed_success.at(config.validation_suite)[0];
  EXPECT_DOUBLE_EQ(result.points[1].success.at(config.validation_suite).mean, seed0);
  EXPECT_DOUBLE_EQ(result.points[2].success.at(config.validation_suite).mean, seed0);
  const Estimate& pooled = first.success.at(config.test_suites[0]);
  EXPECT_LE(pooled.low, pooled.mean);
  EXPECT_GE(pooled.high, pooled.mean);
  ASSERT_TRUE(result.references.count("pid"));
  EXPECT_EQ(result.references.at("pid").size(), 2u);
  // a verdict per run: seed 0's flat curve has plateaued at its first checkpoint, seed 1 has one point
  ASSERT_EQ(result.verdicts.size(), 2u);
  EXPECT_EQ(result.verdicts[0].verdict.status, PlateauVerdict::Status::plateau);
  EXPECT_EQ(result.verdicts[0].verdict.best_steps, 1000);
  EXPECT_EQ(result.verdicts[1].verdict.status, PlateauVerdict::Status::too_short);

  for (const char* suffix : {".md", ".csv", ".png", "-hours.png"})
    EXPECT_TRUE(fs::exists(dir / ("scaling" + std::string(suffix)))) << suffix;
  const std::string csv = read_file(dir / "scaling.csv");
  EXPECT_NE(csv.find("\nppo,ppo@1000,1000,"), std::string::npos) << csv;
  EXPECT_NE(csv.find(",0;1," + config.validation_suite + ","), std::string::npos) << csv;
  EXPECT_NE(read_file(dir / "scaling.md").find("| ppo | 0 |"), std::string::npos);
  // the generated rows name the checkpoints relative to their own folder
  const std::string rows = read_file(dir / "scaling-runs" / "scaling_rows.json");
  EXPECT_NE(rows.find("\"../ppo-seed0/checkpoints/policy-2000.ckpt\""), std::string::npos) << rows;

  // a second run of the prefix is refused; resumed, it re-reads the records and runs nothing
  EXPECT_NE(input_error_of([&] { run_scaling(config, default_registry()); }).find("--resume"), std::string::npos);
  const fs::path records = dir / "scaling-runs" / "runs" / "ppo@2000" / "seed0" / "short" / "episodes.jsonl";
  ASSERT_TRUE(fs::exists(records));
  const std::string recorded = read_file(records);
  config.resume = true;
  const ScalingResult resumed = run_scaling(config, default_registry());
  EXPECT_EQ(read_file(records), recorded);
  ASSERT_EQ(resumed.points.size(), 3u);
  EXPECT_DOUBLE_EQ(resumed.points[0].success.at(config.validation_suite).mean,
                   first.success.at(config.validation_suite).mean);
}

TEST(Scaling, BadInputIsNamedBeforeAnyEpisode) {
  const fs::path dir = test::temp_dir("scaling/bad");
  ScalingConfig config;
  config.out = dir / "scaling";
  const fs::path run = fake_run(dir, 0, {1000});
  config.runs = {{"ppo", run}};
  config.validation_suite = "hybrid-test";
  EXPECT_NE(input_error_of([&] { run_scaling(config, default_registry()); }).find("never on test routes"),
            std::string::npos);
  config.validation_suite = "validation";
  config.test_suites = {"validation"};
  EXPECT_NE(input_error_of([&] { run_scaling(config, default_registry()); }).find("both the validation suite and a test"),
            std::string::npos);
  config.test_suites = {"hybrid-test"};
  config.runs = {{"mppi-d+pid", run}};
  EXPECT_NE(input_error_of([&] { run_scaling(config, default_registry()); }).find("'mppi-d+pid' is no learned row"),
            std::string::npos);
  config.runs = {{"no-such-row", run}};
  EXPECT_NE(input_error_of([&] { run_scaling(config, default_registry()); }).find("'no-such-row'"), std::string::npos);
  config.runs = {{"ppo", run}, {"ppo", run}};
  EXPECT_NE(input_error_of([&] { run_scaling(config, default_registry()); }).find("are both seed 0 of row 'ppo'"),
            std::string::npos);
  config.runs = {{"ppo", run}};
  config.references = {"no-such-reference"};
  EXPECT_NE(input_error_of([&] { run_scaling(config, default_registry()); }).find("no reference row"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "scaling-runs" / "runs")) << "no episode ran";
}

}  // namespace
}  // namespace offroad
