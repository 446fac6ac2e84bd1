// The pieces resume, shards and merge stand on, through the library: reading episodes.jsonl back
// (a kill's partial line, a corrupt line), naming the field where two runs differ, shard parsing,
// stopping a run early and abandoning a running episode, and shards merged into one run.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/json_reader.h"
#include "core/paths.h"
#include "harness/evaluation.h"
#include "harness/run_files.h"
#include "offroad/error.h"
#include "offroad/registry.h"
#include "scenario/suite.h"
#include "short_suite.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;

std::vector<nlohmann::json> deterministic(const std::vector<EpisodeRecord>& records) {
  std::vector<nlohmann::json> out;
  for (const auto& r : records) out.push_back(r.deterministic_json());
  return out;
}

nlohmann::json summary_without_timing(const fs::path& dir) {
  nlohmann::json s = JsonDocument::load(dir / "summary.json").json();
  s.erase("run");
  s.erase("jobs");
  for (const char* timing : {"time_per_decision_ms", "wall_per_decision_ms"}) s["metrics"].erase(timing);
  return s;
}

std::string line_of(const EpisodeRecord& r) { return to_json(r).dump() + "\n"; }

EpisodeRecord sample_record(int route_index, uint64_t seed) {
  EpisodeRecord r;
  r.suite = "s";
  r.category = "hybrid";
  r.route = "route-" + std::to_string(route_index);
  r.route_index = route_index;
  r.controller = "pid";
  r.seed = seed;
  r.outcome = Outcome::success;
  r.completion = 1.0;
  return r;
}

TEST(EpisodeLog, DropsAPartialLastLineOnly) {
  const std::string two = line_of(sample_record(0, 1)) + line_of(sample_record(1, 1));
  const std::string cut = line_of(sample_record(2, 1)).substr(0, 40);
  const EpisodeLog log = parse_episode_log(two + cut, "episodes.jsonl");
  EXPECT_TRUE(log.dropped_partial_line);
  ASSERT_EQ(log.records.size(), 2u);
  EXPECT_EQ(log.records[1].route, "route-1");
  EXPECT_EQ(log.lines, (std::vector<int>{1, 2}));
  EXPECT_EQ(log.complete_text, two);
  EXPECT_FALSE(parse_episode_log(two, "episodes.jsonl").dropped_partial_line);
}

TEST(EpisodeLog, ACorruptCompleteLineIsAnInputErrorNamingIt) {
  const std::string text = line_of(sample_record(0, 1)) + "{\"suite\": 3}\n" + line_of(sample_record(1, 1));
  try {
    parse_episode_log(text, "run/episodes.jsonl");
    FAIL() << "a corrupt line was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("run/episodes.jsonl:2"), std::string::npos) << e.what();
  }
}

TEST(RunFiles, FirstDifferenceNamesTheField) {
  const nlohmann::json a = {{"seed", 1}, {"config", {{"gain", 0.5}, {"list", {1, 2}}}}};
  EXPECT_EQ(first_difference(a, a), "");
  nlohmann::json b = a;
  b["config"]["gain"] = 0.7;
  EXPECT_EQ(first_difference(a, b), "config.gain");
  b = a;
  b["config"]["list"][1] = 3;
  EXPECT_EQ(first_difference(a, b), "config.list[1]");
  b = a;
  b["config"]["list"].push_back(3);
  EXPECT_EQ(first_difference(a, b), "config.list[2]");
  const nlohmann::json grid = nlohmann::json::parse(R"([{"v": 1}, [{"v": 2}, 3]])");
  nlohmann::json other = grid;
  other[1][0]["v"] = 4;
  EXPECT_EQ(first_difference(grid, other), "[1][0].v");
  b = a;
  b["extra"] = true;
  EXPECT_EQ(first_difference(a, b), "extra");
  try {
    check_same_run(a, b, "out/run.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("out/run.json: recorded run has extra = absent, this command has true"),
              std::string::npos)
        << e.what();
  }
}

TEST(RunFiles, ParseShard) {
  const Shard s = parse_shard("1/3");
  EXPECT_EQ(s.index, 1);
  EXPECT_EQ(s.count, 3);
  EXPECT_TRUE(s.contains(4));
  EXPECT_FALSE(s.contains(3));
  for (const char* bad : {"3/3", "0/0", "-1/2", "1", "a/2", "1/2x", "/2"})
    EXPECT_THROW(parse_shard(bad), InputError) << bad;
}

TEST(Resume, StoppedRunThenResumeEqualsAnUninterruptedRun) {
  const fs::path root = fs::path(OFFROAD_TEST_TMP) / "resume";
  fs::remove_all(root / "whole");
  fs::remove_all(root / "stopped");
  const EvalResult whole = run_evaluation(short_config(root / "whole"), default_registry());
  ASSERT_EQ(whole.records.size(), 8u);
  EXPECT_FALSE(whole.partial);

  // stop after the second finished episode, with one worker: exactly two are recorded
  StopRequest stop;
  EvalConfig first = short_config(root / "stopped");
  first.jobs = 1;
  first.stop = &stop;
  int finished = 0;
  first.on_episode = [&](const EpisodeRecord&) {
    if (++finished == 2) stop.stop = true;
  };
  const EvalResult partial = run_evaluation(first, default_registry());
  EXPECT_TRUE(partial.partial);
  EXPECT_EQ(partial.records.size(), 2u);
  const nlohmann::json summary = JsonDocument::load(root / "stopped" / "summary.json").json();
  EXPECT_EQ(summary["partial"], true);
  EXPECT_EQ(summary["episodes_done"], 2);
  EXPECT_EQ(summary["episodes_expected"], 8);

  // a kill in the middle of writing a third record leaves half a line behind
  {
    std::ofstream(root / "stopped" / "episodes.jsonl", std::ios::app) << line_of(whole.records[5]).substr(0, 100);
  }
  EvalConfig again = short_config(root / "stopped");
  again.resume = true;
  int ran = 0;
  again.on_episode = [&](const EpisodeRecord&) { ++ran; };
  const EvalResult resumed = run_evaluation(again, default_registry());
  EXPECT_EQ(ran, 6);
  EXPECT_FALSE(resumed.partial);
  EXPECT_EQ(deterministic(resumed.records), deterministic(whole.records));
  const EpisodeLog on_disk = read_episode_log(root / "stopped" / "episodes.jsonl");
  EXPECT_FALSE(on_disk.dropped_partial_line);
  EXPECT_EQ(deterministic(on_disk.records), deterministic(whole.records));
  EXPECT_EQ(summary_without_timing(root / "stopped"), summary_without_timing(root / "whole"));
}

TEST(Resume, RefusesADifferentRunNamingTheField) {
  const fs::path out = fs::path(OFFROAD_TEST_TMP) / "resume" / "refuse";
  fs::remove_all(out);
  StopRequest stopped;
  stopped.stop = true;  // records run.json and nothing else
  EvalConfig config = short_config(out);
  config.stop = &stopped;
  EXPECT_TRUE(run_evaluation(config, default_registry()).partial);
  auto refused_for = [&](EvalConfig other, const std::string& field) {
    other.resume = true;
    other.stop = &stopped;
    try {
      run_evaluation(other, default_registry());
      ADD_FAILURE() << "resume accepted a different " << field;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("recorded run has " + field), std::string::npos) << e.what();
    }
  };
  EvalConfig seed = short_config(out);
  seed.seed = 12;
  refused_for(seed, "seed");
  EvalConfig gain = short_config(out);
  gain.controller_config = {{"tracker_cruise_speed", 4.0}};
  refused_for(gain, "controller_config.tracker_cruise_speed");
  EvalConfig shard = short_config(out);
  shard.shard = {1, 2};
  refused_for(shard, "shard");
  EvalConfig limit = short_config(out);
  limit.episode.decision_time_limit_s = 0.5;
  refused_for(limit, "episode.decision_time_limit_s");
  EvalConfig nowhere = short_config(fs::path(OFFROAD_TEST_TMP) / "resume" / "no-such-run");
  nowhere.resume = true;
  EXPECT_THROW(run_evaluation(nowhere, default_registry()), InputError);
}

// Sets the abandon flag from inside an episode, as a second Ctrl-C would while it runs.
class AbandoningController : public Controller {
 public:
  explicit AbandoningController(StopRequest* stop) : stop_(stop) {}
  std::string name() const override { return "abandoning"; }
  ObservationSpec observation_spec() const override { return {}; }
  void reset(const EpisodeContext&) override { decisions_ = 0; }
  Action decide(const Observation&) override {
    if (++decisions_ == 3) {
      stop_->stop = true;
      stop_->abandon = true;
    }
    return {0.0, 0.3};
  }

 private:
  StopRequest* stop_;
  int decisions_ = 0;
};

TEST(Resume, AnAbandonedEpisodeIsNotRecorded) {
  StopRequest stop;
  ControllerRegistry registry;
  registry.add({"abandoning", "test", [&] { return std::make_unique<AbandoningController>(&stop); }, "resume_test"});
  EvalConfig config = short_config(fs::path(OFFROAD_TEST_TMP) / "resume" / "abandoned");
  fs::remove_all(config.out_dir);
  config.controller = "abandoning";
  config.jobs = 1;
  config.stop = &stop;
  const EvalResult result = run_evaluation(config, registry);
  EXPECT_TRUE(result.partial);
  EXPECT_TRUE(result.records.empty());
  EXPECT_TRUE(read_episode_log(config.out_dir / "episodes.jsonl").records.empty());
  EXPECT_EQ(JsonDocument::load(config.out_dir / "summary.json").json()["episodes_done"], 0);
}

TEST(Shards, MergedShardsEqualOneRun) {
  const fs::path root = fs::path(OFFROAD_TEST_TMP) / "resume" / "shards";
  fs::remove_all(root);
  const EvalResult whole = run_evaluation(short_config(root / "whole"), default_registry());
  std::vector<fs::path> shards;
  size_t total = 0;
  for (int i = 0; i < 3; ++i) {
    EvalConfig config = short_config(root / ("shard" + std::to_string(i)));
    config.shard = {i, 3};
    const EvalResult part = run_evaluation(config, default_registry());
    for (const auto& r : part.records) EXPECT_EQ((r.route_index * 2 + (r.seed - 11)) % 3, static_cast<uint64_t>(i));
    total += part.records.size();
    shards.push_back(config.out_dir);
  }
  EXPECT_EQ(total, 8u);
  const EvalResult merged = merge_evaluations(root / "merged", shards);
  EXPECT_EQ(deterministic(merged.records), deterministic(whole.records));
  EXPECT_EQ(deterministic(read_episode_log(root / "merged" / "episodes.jsonl").records), deterministic(whole.records));
  EXPECT_EQ(summary_without_timing(root / "merged"), summary_without_timing(root / "whole"));
  nlohmann::json merged_run = JsonDocument::load(root / "merged" / "run.json").json(),
                 whole_run = JsonDocument::load(root / "whole" / "run.json").json();
  merged_run.erase("run");
  whole_run.erase("run");
  EXPECT_EQ(merged_run, whole_run);

  auto refused = [&](const std::vector<fs::path>& dirs, const std::string& needle) {
    try {
      merge_evaluations(root / "refused", dirs);
      ADD_FAILURE() << "merge accepted: " << needle;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  refused({shards[0], shards[1]}, "2 of 8 episodes are missing (short-2 seed 11");
  refused({shards[0], shards[1], shards[2], shards[1]}, "is recorded twice");
  EvalConfig other = short_config(root / "other");
  other.shard = {2, 3};
  other.seed = 12;
  run_evaluation(other, default_registry());
  refused({shards[0], shards[1], other.out_dir}, "differ in seed");
}

}  // namespace
}  // namespace offroad
