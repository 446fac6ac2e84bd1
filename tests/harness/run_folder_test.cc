// An output folder that holds a run is never silently replaced; a controller that cannot start is
// one error before the first episode, not a controller_error in each; a failed record write stops
// the run with what is on disk still valid for --resume; and a run starts no more workers than it
// has episodes.
#include <gtest/gtest.h>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <functional>

#include "../input_error_of.h"
#include "../temp_dir.h"
#include "core/json_reader.h"
#include "core/run_folder.h"
#include "harness/evaluation.h"
#include "harness/run_files.h"
#include "offroad/error.h"
#include "offroad/registry.h"
#include "short_suite.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;
using test::input_error_of;
using test::temp_dir;

std::vector<nlohmann::json> deterministic(const std::vector<EpisodeRecord>& records) {
  std::vector<nlohmann::json> out;
  for (const auto& r : records) out.push_back(r.deterministic_json());
  return out;
}

TEST(RunFolder, ANewRunIsRefusedOverAnOldOneUnlessResumedOrOverwritten) {
  const fs::path out = temp_dir("run_folder/refuse");
  // an interrupted run: two of eight episodes
  StopRequest stop;
  EvalConfig first = short_config(out);
  first.jobs = 1;
  first.stop = &stop;
  int finished = 0;
  first.on_episode = [&](const EpisodeRecord&) {
    if (++finished == 2) stop.stop = true;
  };
  ASSERT_TRUE(run_evaluation(first, default_registry()).partial);
  const std::string before = read_file(out / "episodes.jsonl");

  // the same controller on fewer routes, and another controller: both refused, nothing touched
  EvalConfig fewer = short_config(out);
  fewer.routes = 1;
  std::string why = input_error_of([&] { run_evaluation(fewer, default_registry()); });
  EXPECT_NE(why.find(out.string() + " holds an unfinished eval of \"pid\" on \"resume-short\" (2 of 8 episodes recorded)"),
            std::string::npos)
      << why;
  EXPECT_NE(why.find("--resume " + out.string()), std::string::npos) << why;
  EXPECT_NE(why.find("--overwrite"), std::string::npos) << why;
  EvalConfig other = short_config(out);
  other.controller = "straight";
  EXPECT_FALSE(input_error_of([&] { run_evaluation(other, default_registry()); }).empty());
  EXPECT_EQ(read_file(out / "episodes.jsonl"), before);

  // --resume and --overwrite together are refused
  EvalConfig both = short_config(out);
  both.resume = both.overwrite = true;
  EXPECT_NE(input_error_of([&] { run_evaluation(both, default_registry()); }).find("--resume and --overwrite"),
            std::string::npos);

  // --overwrite replaces the run: its files now hold only the new one
  other.overwrite = true;
  const EvalResult replaced = run_evaluation(other, default_registry());
  EXPECT_EQ(replaced.records.size(), 8u);
  EXPECT_EQ(JsonDocument::load(out / "run.json").json()["controller"], "straight");
  const EpisodeLog log = read_episode_log(out / "episodes.jsonl");
  ASSERT_EQ(log.records.size(), 8u);
  for (const auto& r : log.records) EXPECT_EQ(r.controller, "straight");
  EXPECT_NE(describe_run_folder(out).find("a finished eval of \"straight\""), std::string::npos)
      << describe_run_folder(out);
}

TEST(RunFolder, DescribesTablesAndTrainings) {
  const fs::path dir = temp_dir("run_folder/describe");
  EXPECT_EQ(describe_run_folder(dir), "");
  EXPECT_EQ(describe_run_folder(dir / "missing"), "");
  write_file_atomic(dir / "table" / "table_run.json", R"({"kind": "table", "name": "core", "rows": [{}, {}]})");
  EXPECT_EQ(describe_run_folder(dir / "table"), "an unfinished table \"core\" of 2 rows");
  write_file_atomic(dir / "table" / "core.json", "{}");
  EXPECT_EQ(describe_run_folder(dir / "table"), "a finished table \"core\" of 2 rows");
  write_file_atomic(dir / "train" / "training.csv", "iteration\n");
  EXPECT_EQ(describe_run_folder(dir / "train"), "an unfinished training (policy.ckpt or training.csv)");
  write_file_atomic(dir / "train" / "run.json", R"({"method": "tadpo", "seed": 2, "env_steps": 4096})");
  EXPECT_EQ(describe_run_folder(dir / "train"), "a training of \"tadpo\" seed 2 (4096 env steps)");
  const std::string why = input_error_of([&] { refuse_to_replace_run(dir / "train", /*resumable=*/false); });
  EXPECT_EQ(why, (dir / "train").string() + " holds a training of \"tadpo\" seed 2 (4096 env steps); replace it "
                                              "with --overwrite (or choose another folder)");
}

// Fails in reset as a learned controller with a bad checkpoint does (InputError), or, as a
// controller with a fault of its own, with any other exception.
class FailingReset : public Controller {
 public:
  explicit FailingReset(bool input_error) : input_error_(input_error) {}
  std::string name() const override { return "failing-reset"; }
  ObservationSpec observation_spec() const override { return {}; }
  void reset(const EpisodeContext&) override {
    if (input_error_) throw InputError("/nope.ckpt: no such policy checkpoint");
    throw std::runtime_error("a fault of this episode");
  }
  Action decide(const Observation&) override { return {0.0, 0.0}; }

 private:
  bool input_error_;
};

TEST(RunFolder, AControllerThatCannotStartIsOneErrorBeforeAnyEpisode) {
  ControllerRegistry registry;
  registry.add({"bad-checkpoint", "test", [] { return std::make_unique<FailingReset>(true); }, "run_folder_test"});
  registry.add({"faulty", "test", [] { return std::make_unique<FailingReset>(false); }, "run_folder_test"});
  const fs::path out = temp_dir("run_folder/probe");
  EvalConfig config = short_config(out / "bad");
  config.controller = "bad-checkpoint";
  int episodes = 0;
  config.on_episode = [&](const EpisodeRecord&) { ++episodes; };
  const std::string why = input_error_of([&] { run_evaluation(config, registry); });
  EXPECT_EQ(why, "controller \"bad-checkpoint\" cannot start: /nope.ckpt: no such policy checkpoint");
  EXPECT_EQ(episodes, 0);
  EXPECT_FALSE(fs::exists(out / "bad" / "run.json"));
  // other faults in reset stay each episode's own
  config = short_config(out / "faulty");
  config.controller = "faulty";
  const EvalResult result = run_evaluation(config, registry);
  ASSERT_EQ(result.records.size(), 8u);
  for (const auto& r : result.records) {
    EXPECT_EQ(r.outcome, Outcome::controller_error);
    EXPECT_EQ(r.detail, "reset: a fault of this episode");
  }
}

TEST(RunFolder, AFailedRecordWriteStopsTheRunAndResumeCompletesIt) {
  const fs::path root = temp_dir("run_folder/enospc");
  const EvalResult whole = run_evaluation(short_config(root / "whole"), default_registry());
  const size_t record_bytes = read_file(root / "whole" / "episodes.jsonl").size() / whole.records.size();
  const size_t run_json_bytes = read_file(root / "whole" / "run.json").size();
  // room for run.json and about two and a half records
  const rlim_t limit = std::max(run_json_bytes + 64, record_bytes * 5 / 2);
  EvalConfig config = short_config(root / "full");  // writes the suite file before the limit is set
  config.jobs = 1;
  const pid_t pid = fork();
  if (pid == 0) {
    // the child never returns into the test runner, whatever happens
    bool named = false;
    try {
      std::signal(SIGXFSZ, SIG_IGN);
      const rlimit fsize{limit, limit};
      setrlimit(RLIMIT_FSIZE, &fsize);
      const std::string why = input_error_of([&] { run_evaluation(config, default_registry()); });
      named = why.find((root / "full" / "episodes.jsonl").string() + ": write failed: File too large") == 0 &&
              why.find("--resume " + (root / "full").string()) != std::string::npos;
    } catch (...) {
    }
    _exit(named ? 0 : 1);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "the write failure was not reported as expected";
  // what is on disk is whole records only, and a resume completes the run as if never stopped
  const EpisodeLog kept = read_episode_log(root / "full" / "episodes.jsonl");
  EXPECT_FALSE(kept.dropped_partial_line);
  EXPECT_GE(kept.records.size(), 1u);
  EXPECT_LT(kept.records.size(), 8u);
  EvalConfig again = short_config(root / "full");
  again.resume = true;
  const EvalResult resumed = run_evaluation(again, default_registry());
  EXPECT_EQ(deterministic(resumed.records), deterministic(whole.records));
}

// Counts the process's threads while it drives.
class ThreadCounter : public Controller {
 public:
  explicit ThreadCounter(std::atomic<int>* most) : most_(most) {}
  std::string name() const override { return "thread-counter"; }
  ObservationSpec observation_spec() const override { return {}; }
  void reset(const EpisodeContext&) override {}
  Action decide(const Observation&) override {
    int threads = 0;
    for ([[maybe_unused]] const auto& entry : fs::directory_iterator("/proc/self/task")) ++threads;
    int seen = most_->load();
    while (threads > seen && !most_->compare_exchange_weak(seen, threads)) {
    }
    return {0.0, 0.5};
  }

 private:
  std::atomic<int>* most_;
};

TEST(RunFolder, NoMoreWorkersThanEpisodes) {
  std::atomic<int> most{0};
  ControllerRegistry registry;
  registry.add({"thread-counter", "test", [&] { return std::make_unique<ThreadCounter>(&most); }, "run_folder_test"});
  EvalConfig config = short_config("");
  config.controller = "thread-counter";
  config.routes = 1;
  config.repeats = 1;
  config.jobs = 1000;
  config.episode.decision_time_limit_s = 0;
  config.episode.world.stuck_time_s = 2;
  ASSERT_EQ(run_evaluation(config, registry).records.size(), 1u);
  // the test's own thread, one worker and what MuJoCo or the renderer may start, not a thousand
  EXPECT_GT(most.load(), 0);
  EXPECT_LT(most.load(), 16);
}

}  // namespace
}  // namespace offroad
