// The one run store (harness/run_store.h): the identity file of a new, resumed or merged run, and the
// records a resumed run and a merge read back through the same code - for an evaluation and for a
// table, whose row runs are evaluation folders.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "../input_error_of.h"
#include "../temp_dir.h"
#include "core/json_reader.h"
#include "core/paths.h"
#include "harness/evaluation.h"
#include "harness/run_store.h"
#include "harness/table.h"
#include "offroad/error.h"
#include "offroad/registry.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;
using test::input_error_of;

EpisodeRecord record(const EpisodeJob& job, const std::string& controller = "pid") {
  EpisodeRecord r;
  r.suite = "s";
  r.category = "hybrid";
  r.route = job.route_id;
  r.route_index = job.route_index;
  r.controller = controller;
  r.seed = job.seed;
  r.outcome = Outcome::success;
  r.completion = 0.5 + 0.1 * job.route_index;
  return r;
}

std::vector<nlohmann::json> deterministic(const std::vector<EpisodeRecord>& records) {
  std::vector<nlohmann::json> out;
  for (const auto& r : records) out.push_back(r.deterministic_json());
  return out;
}

TEST(RunStore, AResumedLogAndMergedShardsGiveTheSameRecordsInListOrder) {
  const fs::path dir = test::temp_dir("run_store/records");
  const EpisodeList episodes({"a", "b", "c"}, 2, 5);
  ASSERT_EQ(episodes.size(), 6u);
  EXPECT_EQ(episodes[3].name(), "b seed 6");
  std::vector<EpisodeRecord> all;
  for (size_t j = 0; j < episodes.size(); ++j) all.push_back(record(episodes[j]));

  // a run killed while writing its fifth record, the episodes in the order they finished
  std::string text;
  for (size_t j : {4, 1, 0, 3}) text += to_json(all[j]).dump() + "\n";
  text += to_json(all[2]).dump().substr(0, 30);
  write_file_atomic(dir / "killed.jsonl", text);
  RecordedEpisodes resumed(episodes);
  std::optional<std::string> controller = "pid";
  const EpisodeLog log = resumed.read(dir / "killed.jsonl", controller, RecordedEpisodes::Twice::in_the_run);
  EXPECT_TRUE(log.dropped_partial_line);
  EXPECT_EQ(resumed.count(), 4u);
  EXPECT_EQ(resumed.missing(), (std::vector<std::string>{"b seed 5", "c seed 6"}));
  // the run then records what is missing
  resumed.set(2, all[2]);
  resumed.set(5, all[5]);

  // the same run in three shards (episode k in shard k mod 3), merged
  RecordedEpisodes merged(episodes);
  std::optional<std::string> unnamed;
  for (int shard = 0; shard < 3; ++shard) {
    std::vector<EpisodeRecord> part;
    for (size_t j = 0; j < episodes.size(); ++j)
      if (static_cast<int>(j % 3) == shard) part.push_back(all[j]);
    write_episode_log(dir / ("shard" + std::to_string(shard) + ".jsonl"), part);
    merged.read(dir / ("shard" + std::to_string(shard) + ".jsonl"), unnamed, RecordedEpisodes::Twice::across_shards);
  }
  EXPECT_EQ(unnamed, "pid");  // taken from the first record
  EXPECT_TRUE(merged.missing().empty());
  const auto from_resume = resumed.take_all(), from_merge = merged.take_all();
  EXPECT_EQ(deterministic(from_resume), deterministic(all));
  EXPECT_EQ(deterministic(from_merge), deterministic(all));
  EXPECT_EQ(resumed.count(), 0u);  // taken
}

TEST(RunStore, ARecordThatIsNotThisRunsOrIsThereTwiceIsNamed) {
  const fs::path dir = test::temp_dir("run_store/bad");
  const EpisodeList episodes({"a", "b"}, 1, 0);
  const EpisodeRecord a = record(episodes[0]), b = record(episodes[1]);
  write_file_atomic(dir / "twice.jsonl", to_json(a).dump() + "\n" + to_json(b).dump() + "\n" + to_json(a).dump() + "\n");
  std::optional<std::string> pid = "pid";
  RecordedEpisodes in_run(episodes);
  EXPECT_EQ(input_error_of([&] { in_run.read(dir / "twice.jsonl", pid, RecordedEpisodes::Twice::in_the_run); }),
            (dir / "twice.jsonl").string() + ":3: episode a seed 0 is recorded twice (also on line 1)");

  write_episode_log(dir / "one.jsonl", {a});
  RecordedEpisodes across(episodes);
  across.read(dir / "one.jsonl", pid, RecordedEpisodes::Twice::across_shards);
  EXPECT_EQ(input_error_of([&] { across.read(dir / "twice.jsonl", pid, RecordedEpisodes::Twice::across_shards); }),
            "merge: episode a seed 0 is recorded twice, at " + (dir / "one.jsonl").string() + ":1 and at " +
                (dir / "twice.jsonl").string() + ":1");

  EpisodeRecord other_route = a;
  other_route.route = "z";
  EpisodeRecord other_seed = a;
  other_seed.seed = 9;
  write_episode_log(dir / "route.jsonl", {other_route});
  write_episode_log(dir / "seed.jsonl", {other_seed});
  write_episode_log(dir / "controller.jsonl", {record(episodes[0], "straight")});
  RecordedEpisodes fresh(episodes);
  const auto why = [&](const char* file) {
    return input_error_of([&] { fresh.read(dir / file, pid, RecordedEpisodes::Twice::in_the_run); });
  };
  EXPECT_NE(why("route.jsonl").find(":1: route_index 0 is route \"a\" in this run, the record says \"z\""),
            std::string::npos);
  EXPECT_NE(why("seed.jsonl").find(":1: episode a (route_index 0) seed 9 is not part of this run"), std::string::npos);
  EXPECT_NE(why("controller.jsonl").find(":1: controller \"straight\", this run's is \"pid\""), std::string::npos);

  // what the run keeps is its own: a record it does not take is skipped, or named by the run
  RecordedEpisodes own(episodes);
  own.read(dir / "twice.jsonl", pid, RecordedEpisodes::Twice::in_the_run,
           [](size_t j, const std::string&) { return j == 1; });
  EXPECT_EQ(own.missing(), std::vector<std::string>{"a seed 0"});
  EXPECT_EQ(input_error_of([&] {
              RecordedEpisodes(episodes).read(dir / "one.jsonl", pid, RecordedEpisodes::Twice::in_the_run,
                                              [](size_t, const std::string& where) -> bool {
                                                throw InputError(where + ": not in shard 1/2");
                                              });
            }),
            (dir / "one.jsonl").string() + ":1: not in shard 1/2");
}

TEST(RunStore, TheIdentityFileOfANewResumedAndMergedRun) {
  const fs::path dir = test::temp_dir("run_store/identity");
  const nlohmann::json identity = {{"kind", "eval"}, {"controller", "pid"}, {"seed", 3}};
  const RunStore store(eval_run_kind(), dir / "run");
  EXPECT_EQ(store.identity_file(), dir / "run" / "run.json");
  EXPECT_EQ(input_error_of([&] { store.resumed_identity(); }),
            "--resume " + (dir / "run").string() + ": no run.json there, so nothing to resume (not an `offroad eval "
            "--out` folder, or one written before resume existed)");
  EXPECT_EQ(input_error_of([&] { RunStore(table_run_kind(), dir / "run").resumed_identity(); }),
            "--resume " + (dir / "run").string() + ": no table_run.json there, so nothing to resume");

  // a new run replaces the records of the one before
  fs::create_directories(dir / "run");
  write_file_atomic(dir / "run" / "episodes.jsonl", "old\n");
  write_file_atomic(dir / "run" / "summary.json", "{}\n");
  store.start(identity);
  EXPECT_FALSE(fs::exists(dir / "run" / "episodes.jsonl"));
  EXPECT_FALSE(fs::exists(dir / "run" / "summary.json"));
  const nlohmann::json recorded = store.resumed_identity();
  EXPECT_TRUE(recorded["run"].is_object());
  EXPECT_EQ(RunStore::recorded_plugins(recorded), recorded["run"].value("plugins", nlohmann::json()));
  EXPECT_TRUE(RunStore::recorded_plugins(nlohmann::json::object()).is_null());
  store.check_resumes(recorded, identity);
  nlohmann::json other = identity;
  other["seed"] = 4;
  EXPECT_NE(input_error_of([&] { store.check_resumes(recorded, other); }).find("seed"), std::string::npos);

  // shards share everything but "shard" and "run"
  nlohmann::json first = identity, second = identity;
  first["shard"] = {{"index", 0}, {"count", 2}};
  second["shard"] = {{"index", 1}, {"count", 2}};
  RunStore(eval_run_kind(), dir / "s0").start(first);
  RunStore(eval_run_kind(), dir / "s1").start(second);
  EXPECT_EQ(shards_identity(eval_run_kind(), {dir / "s0", dir / "s1"}), identity);
  second["seed"] = 4;
  RunStore(eval_run_kind(), dir / "s2").start(second);
  EXPECT_EQ(input_error_of([&] { shards_identity(eval_run_kind(), {dir / "s0", dir / "s2"}); }),
            (dir / "s2" / "run.json").string() + ": not the same run as " + (dir / "s0").string() +
                " (they differ in seed)");
  write_file_atomic(dir / "s0" / "table_run.json", identity.dump());
  EXPECT_EQ(input_error_of([&] { shards_identity(table_run_kind(), {dir / "s0"}); }),
            (dir / "s0" / "table_run.json").string() + ": not the table_run.json of an `offroad table` folder");
  EXPECT_EQ(input_error_of([&] { shards_identity(eval_run_kind(), {}); }),
            "merge: give the output folders of the shards to merge");
}

// A table stores each row run as an evaluation folder, so its resume and its merge go through the
// same run store as an evaluation's: a resumed table and a merged one hold the same records as the
// table run in one piece.
TEST(RunStore, ATableResumedAndATableMergedHoldTheRecordsOfOneRun) {
  const fs::path root = test::temp_dir("run_store/table");
  TableConfig config;
  config.rows = "straight";
  config.suites = {"obstacles"};
  config.routes = 3;
  config.jobs = 2;
  config.repeats = 2;
  config.name = "t";
  const auto row_records = [](const fs::path& table) {
    return read_episode_log(table / "runs" / "straight" / "obstacles" / "episodes.jsonl").records;
  };

  config.out_dir = root / "whole";
  ASSERT_EQ(run_table(config, default_registry()).failed_rows, 0);
  const auto whole = deterministic(row_records(root / "whole"));
  ASSERT_EQ(whole.size(), 6u);

  // a table killed during its row: the row run kept two episodes, the last one's line cut short
  fs::copy(root / "whole", root / "resumed", fs::copy_options::recursive);
  const fs::path log = root / "resumed" / "runs" / "straight" / "obstacles" / "episodes.jsonl";
  const std::string text = read_file(log);
  size_t second_line_end = text.find('\n', text.find('\n') + 1);
  write_file_atomic(log, text.substr(0, second_line_end + 1) + text.substr(second_line_end + 1, 25));
  fs::remove(root / "resumed" / "t.json");
  config.out_dir = root / "resumed";
  config.resume = true;
  const TableResult resumed = run_table(config, default_registry());
  EXPECT_EQ(resumed.failed_rows, 0);
  EXPECT_EQ(deterministic(row_records(root / "resumed")), whole);

  config.resume = false;
  std::vector<fs::path> shards;
  for (int i = 0; i < 2; ++i) {
    config.shard = {i, 2};
    config.out_dir = root / ("shard" + std::to_string(i));
    shards.push_back(config.out_dir);
    ASSERT_EQ(run_table(config, default_registry()).failed_rows, 0);
  }
  ASSERT_EQ(merge_tables(root / "merged", shards).failed_rows, 0);
  EXPECT_EQ(deterministic(row_records(root / "merged")), whole);
  // and the merged table's identity is the whole run's
  nlohmann::json merged_run = JsonDocument::load(root / "merged" / "table_run.json").json(),
                 whole_run = JsonDocument::load(root / "whole" / "table_run.json").json();
  merged_run.erase("run");
  whole_run.erase("run");
  EXPECT_EQ(merged_run, whole_run);
}

}  // namespace
}  // namespace offroad
