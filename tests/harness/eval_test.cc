// The evaluation harness end to end on the committed suites: reproducibility across --jobs, the
// files it writes, and that the suites separate a sensible controller from a naive one.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/json_reader.h"
#include "harness/evaluation.h"
#include "offroad/registry.h"

namespace offroad {

namespace fs = std::filesystem;

namespace {
EvalResult evaluate(const std::string& controller, const std::string& suite, int routes, int jobs,
                    const fs::path& out = {}, int repeats = 1) {
  EvalConfig config;
  config.controller = controller;
  config.suite = suite;
  config.routes = routes;
  config.jobs = jobs;
  config.repeats = repeats;
  config.seed = 3;
  config.out_dir = out;
  config.progress = false;
  return run_evaluation(config, default_registry());
}
}  // namespace

TEST(Evaluation, SameSeedSameRecordsForAnyJobCount) {
  const EvalResult one = evaluate("pid", "hybrid", 3, 1, {}, 2);
  const EvalResult two = evaluate("pid", "hybrid", 3, 2, {}, 2);
  ASSERT_EQ(one.records.size(), 6u);
  ASSERT_EQ(two.records.size(), 6u);
  for (size_t i = 0; i < one.records.size(); ++i)
    EXPECT_EQ(one.records[i].deterministic_json(), two.records[i].deterministic_json()) << "episode " << i;
  EXPECT_EQ(one.records[0].seed, 3u);
  EXPECT_EQ(one.records[1].seed, 4u);
}

TEST(Evaluation, WritesOneRecordPerEpisodeAndASummary) {
  const fs::path out = fs::path(OFFROAD_TEST_TMP) / "eval_files";
  fs::remove_all(out);
  const EvalResult result = evaluate("straight", "obstacles", 2, 2, out);
  std::ifstream in(out / "episodes.jsonl");
  std::string line;
  int lines = 0;
  while (std::getline(in, line)) {
    const auto record = record_from_json(nlohmann::json::parse(line), "episodes.jsonl");
    EXPECT_EQ(record.controller, "straight");
    ++lines;
  }
  EXPECT_EQ(lines, 2);
  const auto summary = JsonDocument::load(out / "summary.json").json();
  EXPECT_EQ(summary["metrics"]["episodes"], 2);
  EXPECT_EQ(summary["suite"], "obstacles");
  EXPECT_TRUE(summary["run"].contains("git_revision"));
}

TEST(Evaluation, PidCompletesMostHybridRoutes) {
  const EvalResult result = evaluate("pid", "hybrid", -1, 2);
  EXPECT_GE(result.metrics["success_rate"].mean, 0.6) << nlohmann::json(to_json(result.metrics)).dump();
  EXPECT_GT(result.metrics["mean_speed"].mean, 3.0);
}

TEST(Evaluation, StraightFailsMostObstacleRoutes) {
  const EvalResult result = evaluate("straight", "obstacles", -1, 2);
  EXPECT_LE(result.metrics["success_rate"].mean, 0.4) << nlohmann::json(to_json(result.metrics)).dump();
}

}  // namespace offroad
