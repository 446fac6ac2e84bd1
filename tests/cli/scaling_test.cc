// Interrupted and split runs through the built binary: a SIGKILL'd eval resumed with --resume, a
// Ctrl-C (SIGINT) that leaves a partial summary and exits 130, resume refusing a different run,
// --shard + `offroad merge`, and mpirun. Each must end with the records and summary of one
// uninterrupted run (timing fields aside).
#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <thread>

#include "../short_suite.h"
#include "../command.h"
#include "core/json_reader.h"
#include "core/paths.h"
#include "harness/episode.h"
#include "harness/run_files.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;
using test::Background;
using test::expect_input_error;
using test::run;
using test::temp_dir;

constexpr int kRoutes = 6, kRepeats = 2, kEpisodes = kRoutes * kRepeats;

// Six short straight routes: an episode is a World build and a few simulated seconds, long enough
// to signal the process between episodes.
fs::path suite_file() {
  static const fs::path file = [] {
    const fs::path dir = fs::path(OFFROAD_TEST_TMP) / "scaling";
    fs::create_directories(dir);
    return test::write_short_suite({"scaling-short", kRoutes, 10.5, 3.0, 15.0}, dir / "short.json");
  }();
  return file;
}

std::string eval_args(const std::string& extra, int seed = 5) {
  return "eval --controller pid --suite " + suite_file().string() + " --repeats " + std::to_string(kRepeats) +
         " --seed " + std::to_string(seed) + " " + extra;
}

std::vector<nlohmann::json> records_of(const fs::path& dir) {
  std::vector<nlohmann::json> out;
  for (const auto& r : read_episode_log(dir / "episodes.jsonl").records) out.push_back(r.deterministic_json());
  return out;
}

nlohmann::json summary_without_timing(const fs::path& dir) {
  nlohmann::json s = JsonDocument::load(dir / "summary.json").json();
  s.erase("run");
  s.erase("jobs");
  for (const char* timing : {"time_per_decision_ms", "wall_per_decision_ms"}) s["metrics"].erase(timing);
  return s;
}

int lines_in(const fs::path& file) {
  std::ifstream in(file);
  int n = 0;
  for (std::string line; std::getline(in, line);) n += !line.empty();
  return n;
}

// Waits until `file` holds at least `lines` records, or the process ends.
bool wait_for_lines(const Background& process, const fs::path& file, int lines) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (std::chrono::steady_clock::now() < deadline) {
    if (lines_in(file) >= lines) return true;
    if (!process.running()) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

// One uninterrupted run, the reference every other test compares with.
const fs::path& reference() {
  static const fs::path dir = [] {
    // one per process: ctest runs this file's tests in parallel processes, each with its own copy
    const fs::path d = temp_dir("scaling/reference-" + std::to_string(::getpid()));
    const auto r = run(eval_args("--jobs 2 --out " + d.string()));
    EXPECT_EQ(r.code, 0) << r.output;
    return d;
  }();
  return dir;
}

void expect_same_as_reference(const fs::path& dir) {
  const auto expected = records_of(reference());
  ASSERT_EQ(expected.size(), static_cast<size_t>(kEpisodes));
  EXPECT_EQ(records_of(dir), expected);
  EXPECT_EQ(summary_without_timing(dir), summary_without_timing(reference()));
}

TEST(Resume, AfterSigkillTheResumedRunEqualsAnUninterruptedOne) {
  const fs::path out = temp_dir("scaling/killed");
  {
    Background eval(eval_args("--jobs 1 --out " + out.string()), out.parent_path() / "killed.log");
    ASSERT_TRUE(eval.started());
    ASSERT_TRUE(wait_for_lines(eval, out / "episodes.jsonl", 3)) << eval.output();
    eval.signal(SIGKILL);
    EXPECT_EQ(eval.wait(), 128 + SIGKILL);
  }
  ASSERT_FALSE(fs::exists(out / "summary.json")) << "the run finished before the kill";
  const int recorded = lines_in(out / "episodes.jsonl");
  ASSERT_LT(recorded, kEpisodes);
  // the kill may land in the middle of a write: leave a partial line, as such a kill does
  {
    std::ofstream(out / "episodes.jsonl", std::ios::app) << "{\"suite\": \"scaling-short\", \"categ";
  }
  const auto resumed = run(eval_args("--jobs 2 --resume " + out.string()));
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("[" + std::to_string(recorded + 1) + "/" + std::to_string(kEpisodes) + "]"),
            std::string::npos)
      << "the resumed run should count on from the recorded episodes: " << resumed.output;
  expect_same_as_reference(out);
}

TEST(Resume, SigintLeavesAPartialSummaryAndResumeCompletesIt) {
  const fs::path out = temp_dir("scaling/interrupted");
  {
    Background eval(eval_args("--jobs 2 --out " + out.string()), out.parent_path() / "interrupted.log");
    ASSERT_TRUE(wait_for_lines(eval, out / "episodes.jsonl", 1)) << eval.output();
    eval.signal(SIGINT);
    EXPECT_EQ(eval.wait(), 130) << eval.output();
    const std::string output = eval.output();
    EXPECT_NE(output.find("offroad: interrupted:"), std::string::npos) << output;
    EXPECT_NE(output.find("resume with: "), std::string::npos) << output;
    // said at once, before the running episodes end, not only in the final report
    const size_t stopping = output.find("offroad: stopping: no new episode starts; waiting for the ");
    EXPECT_NE(stopping, std::string::npos) << output;
    EXPECT_LT(stopping, output.find("offroad: interrupted:")) << output;
    EXPECT_NE(output.find("--resume " + out.string()), std::string::npos) << output;
  }
  const nlohmann::json summary = JsonDocument::load(out / "summary.json").json();
  EXPECT_EQ(summary["partial"], true);
  EXPECT_EQ(summary["episodes_expected"], kEpisodes);
  EXPECT_LT(summary["episodes_done"].get<int>(), kEpisodes);
  EXPECT_EQ(summary["episodes_done"].get<int>(), lines_in(out / "episodes.jsonl"));
  const auto resumed = run(eval_args("--resume " + out.string()));
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  expect_same_as_reference(out);
  EXPECT_EQ(JsonDocument::load(out / "summary.json").json()["partial"], false);
}

TEST(Resume, RefusesADifferentRun) {
  const fs::path out = temp_dir("scaling/refuse");
  ASSERT_EQ(run(eval_args("--routes 1 --out " + out.string())).code, 0);
  expect_input_error(run(eval_args("--routes 1 --resume " + out.string(), 9)), "recorded run has seed = 5");
  expect_input_error(run(eval_args("--routes 2 --resume " + out.string())), "recorded run has route");
  expect_input_error(run(eval_args("--routes 1 --config '{\"tracker_cruise_speed\": 4}' --resume " + out.string())),
                     "controller_config.tracker_cruise_speed");
  expect_input_error(run(eval_args("--resume " + (out / "nothing").string())), "no run.json");
  expect_input_error(run(eval_args("--routes 1 --out /tmp --resume " + out.string())), "give only --resume");
}

TEST(Shards, MergedShardsEqualOneRun) {
  const fs::path root = temp_dir("scaling/shards");
  std::string dirs;
  for (int i = 0; i < 2; ++i) {
    const fs::path dir = root / ("shard" + std::to_string(i));
    const auto r = run(eval_args("--shard " + std::to_string(i) + "/2 --out " + dir.string()));
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_EQ(lines_in(dir / "episodes.jsonl"), kEpisodes / 2);
    dirs += " " + dir.string();
  }
  const auto merged = run("merge " + (root / "merged").string() + dirs);
  ASSERT_EQ(merged.code, 0) << merged.output;
  expect_same_as_reference(root / "merged");
  // merging again into a folder that holds the merged run: refused, unless --overwrite
  expect_input_error(run("merge " + (root / "merged").string() + dirs), "holds a finished eval");
  expect_input_error(run("merge " + (root / "shard0").string() + dirs), "is also one of the shards' folders");
  ASSERT_EQ(run("merge --overwrite " + (root / "merged").string() + dirs).code, 0);
  expect_same_as_reference(root / "merged");
  expect_input_error(run("merge " + (root / "half").string() + " " + (root / "shard0").string()),
                     "6 of 12 episodes are missing");
  expect_input_error(run(eval_args("--shard 2/2")), "--shard \"2/2\"");
  expect_input_error(run(eval_args("--shard 0/0")), "N must be >= 1");
  expect_input_error(run("merge " + (root / "x").string() + " " + root.string()), "neither run.json");
}

TEST(Shards, TableShardsMergeIntoTheTableOfOneRun) {
  const fs::path root = temp_dir("scaling/table");
  const std::string table = "table --rows pid --routes 1 --name t ";
  ASSERT_EQ(run(table + "--out " + (root / "whole").string()).code, 0);
  for (int i = 0; i < 2; ++i) {
    const auto r = run(table + "--shard " + std::to_string(i) + "/2 --out " + (root / std::to_string(i)).string());
    ASSERT_EQ(r.code, 0) << r.output;
  }
  const auto merged = run("merge " + (root / "merged").string() + " " + (root / "0").string() + " " +
                          (root / "1").string());
  ASSERT_EQ(merged.code, 0) << merged.output;
  auto without_timing = [](const fs::path& file) {
    nlohmann::json t = JsonDocument::load(file).json();
    t.erase("run");
    for (auto& row : t["rows"])
      for (auto& [category, metrics] : row["categories"].items())
        for (const char* timing : {"time_per_decision_ms", "wall_per_decision_ms"}) metrics.erase(timing);
    return t;
  };
  EXPECT_EQ(without_timing(root / "merged" / "t.json"), without_timing(root / "whole" / "t.json"));
  for (const char* row : {"pid"})
    for (const char* suite : {"slopes", "obstacles", "hybrid"})
      EXPECT_EQ(records_of(root / "merged" / "runs" / row / suite), records_of(root / "whole" / "runs" / row / suite))
          << row << " " << suite;
}

TEST(Mpi, TwoRanksWriteTheFilesOfOneProcess) {
  if (test::shell("command -v mpirun").code != 0) GTEST_SKIP() << "mpirun is not installed (openmpi-bin)";
  const fs::path out = temp_dir("scaling/mpi");
  // CI runs as root, which OpenMPI refuses unless told otherwise. Under the asan preset the ranks
  // run without LeakSanitizer: OpenMPI dlcloses its MCA components in MPI_Finalize, leaving ~120 kB
  // in ~3 300 allocations per rank that LSan can only attribute to "<unknown module>" (so no
  // suppression by library can match them); the code the ranks run is leak-checked by every other
  // harness test. (ASAN_OPTIONS is ignored by a build without ASan.)
  const auto r = run(eval_args("--out " + out.string()),
                     "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 mpirun -n 2 --oversubscribe "
                     "-x ASAN_OPTIONS=\"${ASAN_OPTIONS:-}:detect_leaks=0\"");
  ASSERT_EQ(r.code, 0) << r.output;
  expect_same_as_reference(out);
}

}  // namespace
}  // namespace offroad
