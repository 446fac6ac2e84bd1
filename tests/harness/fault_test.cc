// Fault containment: a controller that misbehaves in every way the harness promises to survive
// (non-finite actions, exceptions of any type, decisions over the time limit) runs 1000 episodes
// through run_evaluation; every episode must come back as a record with the right outcome, and
// the process must not grow. A physics blow-up must end as sim_unstable.
#include <gtest/gtest.h>

#include <malloc.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "core/json_reader.h"
#include "core/paths.h"
#include "core/random.h"
#include "harness/decision_watchdog.h"
#include "harness/episode.h"
#include "harness/evaluation.h"
#include "harness/run_files.h"
#include "offroad/error.h"
#include "offroad/registry.h"
#include "scenario/suite.h"
#include "terrain/generator.h"

#if defined(__SANITIZE_THREAD__)
#define OFFROAD_TSAN 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define OFFROAD_TSAN 1
#endif
#endif
#if defined(OFFROAD_TSAN) || defined(__SANITIZE_ADDRESS__)
#define OFFROAD_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define OFFROAD_SANITIZED 1
#endif
#endif

namespace offroad {
namespace {

namespace fs = std::filesystem;

// s; the slow fault sleeps 0.8 s (and so is cut off at the limit by the watchdog, then returns late),
// a normal decision takes microseconds: 0.5 s leaves room for a loaded machine's scheduling.
constexpr double kDecisionLimit = 0.5;
constexpr int kRoutes = 8;
#ifdef OFFROAD_TSAN
// Under ThreadSanitizer the 1000 episodes took 870 s on the loaded 2-core machine (ASan: ~100 s): every
// World build is malloc-heavy MuJoCo model compilation, which TSan intercepts. 200 episodes (~45 s on
// an idle machine) exercise the workers' sharing as well as 1000 do; the memory check is off there.
constexpr int kRepeats = 25;
#else
constexpr int kRepeats = 125;           // 8 x 125 = 1000 episodes
#endif
constexpr int kEpisodes = kRoutes * kRepeats;

enum class Fault { none, nan_action, infinite_action, throws, throws_non_std, throws_in_reset, throws_in_spec, slow };

// The fault an episode gets, from the controller's seed: about a third drive normally, 1 in 20 is
// slow (each costs 0.5 s of wall clock), the rest fail in the other ways (each >= 1 in 20).
Fault fault_for(uint64_t controller_seed) {
  const uint64_t r = controller_seed % 20;
  if (r < 7) return Fault::none;
  if (r < 9) return Fault::nan_action;
  if (r < 11) return Fault::infinite_action;
  if (r < 14) return Fault::throws;
  if (r < 16) return Fault::throws_non_std;
  if (r < 18) return Fault::throws_in_reset;
  if (r < 19) return Fault::throws_in_spec;
  return Fault::slow;
}
// The decision at which the fault strikes (0-based), so that faulty episodes drive a little first.
int fault_decision(uint64_t controller_seed) { return static_cast<int>((controller_seed >> 8) % 4); }

// The controller's seed as run_episode derives it from the episode seed and the route; the test
// recomputes it to know which fault each record must show. If the derivation changes, the outcome
// checks below fail loudly rather than pass.
uint64_t controller_seed(uint64_t episode_seed, const std::string& route) {
  return derive_seed(episode_seed, {hash_name(route.c_str()), hash_name("controller")});
}

/// Drives towards the goal at part throttle, and misbehaves as fault_for() says.
class FaultInjectingController : public Controller {
 public:
  std::string name() const override { return "faulty"; }
  ObservationSpec observation_spec() const override {
    if (fault_ == Fault::throws_in_spec) throw std::invalid_argument("injected fault in observation_spec");
    return {};
  }
  void reset(const EpisodeContext& context) override {
    seed_ = context.seed;
    fault_ = fault_for(seed_);
    strike_at_ = fault_decision(seed_);
    decision_ = 0;
    goal_ = context.route->goal;
    if (fault_ == Fault::throws_in_reset) throw std::runtime_error("injected fault in reset");
  }
  Action decide(const Observation& observation) override {
    const int decision = decision_++;
    if (decision == strike_at_) {
      switch (fault_) {
        case Fault::nan_action: return {std::numeric_limits<double>::quiet_NaN(), 0.5};
        case Fault::infinite_action: return {0.0, -std::numeric_limits<double>::infinity()};
        case Fault::throws:
          throw std::runtime_error("injected fault at decision " + std::to_string(decision) + " (seed " +
                                   std::to_string(seed_) + ")");
        case Fault::throws_non_std: throw 42;  // plugins are foreign code: anything can be thrown
        case Fault::slow: std::this_thread::sleep_for(std::chrono::milliseconds(800)); break;
        case Fault::none:
        case Fault::throws_in_reset:
        case Fault::throws_in_spec: break;
      }
    }
    const Pose2& pose = observation.state.pose;
    const double bearing = std::atan2(goal_.y - pose.y, goal_.x - pose.x);
    const double error = std::remainder(bearing - pose.yaw, 2 * M_PI);
    return {std::clamp(error, -1.0, 1.0), 0.4};
  }

 private:
  uint64_t seed_ = 0;
  Fault fault_ = Fault::none;
  int strike_at_ = 0, decision_ = 0;
  Vec2 goal_;
};

/// Full throttle straight ahead: harmless on a sound vehicle.
class FullThrottleController : public Controller {
 public:
  std::string name() const override { return "full-throttle"; }
  ObservationSpec observation_spec() const override { return {}; }
  void reset(const EpisodeContext&) override {}
  Action decide(const Observation&) override { return {0.0, 1.0}; }
};

// act() blocks until the gate opens: a deadlocked plugin, as far as the harness can tell.
struct Gate {
  std::mutex mutex;
  std::condition_variable cv;
  bool open = false;
  std::atomic<int> inside{0};
  void wait() {
    ++inside;
    std::unique_lock lock(mutex);
    cv.wait(lock, [&] { return open; });
    --inside;
  }
  void set(bool value) {
    {
      std::lock_guard lock(mutex);
      open = value;
    }
    cv.notify_all();
  }
};
Gate& hang_gate() {
  static Gate gate;
  return gate;
}

/// Drives toward the goal, but its third decision hangs while the gate is shut.
class HangingController : public Controller {
 public:
  std::string name() const override { return "hanging"; }
  ObservationSpec observation_spec() const override { return {}; }
  void reset(const EpisodeContext&) override { decision_ = 0; }
  Action decide(const Observation&) override {
    if (decision_++ == 2) hang_gate().wait();
    return {0.0, 0.4};
  }

 private:
  int decision_ = 0;
};

// Waits (bounded) for the abandoned helpers to come back once the gate is open.
void expect_stuck_threads_drain(int baseline) {
  for (int i = 0; i < 500 && stuck_decision_threads() > baseline; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(stuck_decision_threads(), baseline);
}

ControllerRegistry test_registry() {
  ControllerRegistry registry;
  registry.add({"faulty", "fault injection", [] { return std::make_unique<FaultInjectingController>(); }, "fault_test"});
  registry.add({"full-throttle", "straight ahead", [] { return std::make_unique<FullThrottleController>(); },
                "fault_test"});
  registry.add({"hanging", "hangs on its third decision while the gate is shut",
                [] { return std::make_unique<HangingController>(); }, "fault_test"});
  return registry;
}

// A suite of short straight routes on a small flat map: each episode is a World build and at most
// ten control steps (time limit 1 s), so a thousand of them fit in well under a minute.
fs::path write_tiny_suite() {
  const fs::path dir = fs::path(OFFROAD_TEST_TMP) / "fault";
  fs::create_directories(dir);
  Suite suite{"fault-tiny", "hybrid", {}};
  for (int i = 0; i < kRoutes; ++i) {
    Route r;
    r.id = "fault-" + std::to_string(i + 1);
    r.category = "hybrid";
    r.terrain = {"flat", 1, {{"size_m", 64}, {"edge_margin_m", 4}}};
    const double y = -14.0 + 4.0 * i;
    r.start = {-6.0, y, 0.0};
    r.goal = {6.0, y};
    r.goal_radius = 1.0;
    r.time_limit_s = 1.0;
    r.reference_path = {{-6.0, y}, {0.0, y}, {6.0, y}};
    suite.routes.push_back(r);
  }
  const fs::path file = dir / "fault-tiny.json";
  write_file_atomic(file, suite_to_json(suite));
  return file;
}

// Resident set size in bytes (second field of /proc/self/statm, in pages), after handing freed heap
// pages back to the kernel: otherwise memory freed in one thread's malloc arena and not yet reused
// stays resident and reads as growth that is not a leak (seen under heavy machine load).
long resident_bytes() {
  malloc_trim(0);
  std::ifstream statm("/proc/self/statm");
  long size = 0, resident = 0;
  statm >> size >> resident;
  return resident * sysconf(_SC_PAGESIZE);
}

TEST(FaultContainment, ThousandFaultyEpisodesAreAllRecordedAndMemoryStaysFlat) {
  const ControllerRegistry registry = test_registry();
  EvalConfig config;
  config.controller = "faulty";
  config.suite = write_tiny_suite().string();
  config.repeats = kRepeats;
  config.seed = 1000;
  config.jobs = 2;
  config.progress = false;
  config.episode.decision_time_limit_s = kDecisionLimit;
  std::atomic<int> finished = 0;
  long rss_after_200 = 0;
  config.on_episode = [&](const EpisodeRecord&) {
    if (++finished == 200) rss_after_200 = resident_bytes();
  };

  const EvalResult result = run_evaluation(config, registry);
  const long rss_after_1000 = resident_bytes();
  RecordProperty("rss_after_200_kb", std::to_string(rss_after_200 >> 10));
  RecordProperty("rss_after_all_kb", std::to_string(rss_after_1000 >> 10));

  ASSERT_EQ(result.records.size(), static_cast<size_t>(kEpisodes));
  std::map<Fault, int> seen;
  for (size_t i = 0; i < result.records.size(); ++i) {
    const EpisodeRecord& r = result.records[i];
    // sorted by (route_index, seed) with nothing missing or doubled
    ASSERT_EQ(r.route_index, static_cast<int>(i) / kRepeats);
    ASSERT_EQ(r.seed, config.seed + i % kRepeats);
    ASSERT_EQ(r.route, "fault-" + std::to_string(r.route_index + 1));
    const uint64_t cseed = controller_seed(r.seed, r.route);
    const Fault fault = fault_for(cseed);
    const int strike = fault_decision(cseed);
    ++seen[fault];
    const std::string where = r.route + " seed " + std::to_string(r.seed) + ": " + outcome_name(r.outcome) +
                              " \"" + r.detail + "\"";
    switch (fault) {
      case Fault::none:
        EXPECT_FALSE(is_fault_outcome(r.outcome)) << where;
        EXPECT_NE(r.outcome, Outcome::none) << where;
        EXPECT_GE(r.decisions, 1) << where;
        break;
      case Fault::nan_action:
      case Fault::infinite_action:
        EXPECT_EQ(r.outcome, Outcome::controller_error) << where;
        EXPECT_EQ(r.detail.rfind("non-finite action", 0), 0u) << where;
        EXPECT_EQ(r.decisions, strike + 1) << where;
        break;
      case Fault::throws:
        EXPECT_EQ(r.outcome, Outcome::controller_error) << where;
        EXPECT_EQ(r.detail, "act: injected fault at decision " + std::to_string(strike) + " (seed " +
                                std::to_string(cseed) + ")")
            << where;
        break;
      case Fault::throws_non_std:
        EXPECT_EQ(r.outcome, Outcome::controller_error) << where;
        EXPECT_EQ(r.detail.rfind("act: ", 0), 0u) << where;
        EXPECT_NE(r.detail.find("unknown exception"), std::string::npos) << where;
        EXPECT_EQ(r.decisions, strike + 1) << where;
        break;
      case Fault::throws_in_reset:
        EXPECT_EQ(r.outcome, Outcome::controller_error) << where;
        EXPECT_EQ(r.detail, "reset: injected fault in reset") << where;
        EXPECT_EQ(r.decisions, 0) << where;
        break;
      case Fault::throws_in_spec:
        EXPECT_EQ(r.outcome, Outcome::controller_error) << where;
        EXPECT_EQ(r.detail, "observation_spec: injected fault in observation_spec") << where;
        EXPECT_EQ(r.decisions, 0) << where;
        break;
      case Fault::slow:
        EXPECT_EQ(r.outcome, Outcome::controller_timeout) << where;
        EXPECT_NE(r.detail.find("did not return within the limit 0.5 s"), std::string::npos) << where;
        EXPECT_EQ(r.decisions, strike + 1) << where;
        break;
    }
    if (testing::Test::HasFailure()) break;  // one broken episode explains the rest
  }
  // every kind of fault was exercised, many times (each is drawn for >= 1 in 20 episodes)
  for (Fault f : {Fault::none, Fault::nan_action, Fault::infinite_action, Fault::throws, Fault::throws_non_std,
                  Fault::throws_in_reset, Fault::throws_in_spec, Fault::slow})
    EXPECT_GE(seen[f], kEpisodes / 100) << "fault " << static_cast<int>(f);
  EXPECT_EQ(result.metrics.episodes, kEpisodes);

#ifndef OFFROAD_SANITIZED
  // Each episode builds and frees a World: an mjModel and mjData of several hundred kB, a 64 x 64
  // heightfield, the controller and the record's trajectory. Leaking any of them on a fault path
  // (the path 2 in 3 of these episodes take) would add at least ~100 kB per episode, so 80 MB over
  // the last 800. The allowance of 24 MB covers what is not a leak: malloc arenas and the records
  // vector still settling after the first 200 episodes (measured: a few MB). Small leaks are the
  // asan preset's LeakSanitizer's to find; under the sanitizers RSS measures their own shadow
  // memory and quarantine instead, so the check is skipped there.
  ASSERT_GT(rss_after_200, 0);
  std::printf("[fault stress] RSS after 200 episodes %ld MB, after %d: %ld MB\n", rss_after_200 >> 20,
              kRoutes * kRepeats, rss_after_1000 >> 20);
  EXPECT_LT(rss_after_1000 - rss_after_200, 24L << 20)
      << "RSS after 200 episodes " << (rss_after_200 >> 20) << " MB, after 1000 " << (rss_after_1000 >> 20) << " MB";
#endif
}

// A vehicle whose drive motors are geared up 1e12 times sits still happily (the settling at the
// start pose brakes with zero drive), but full throttle makes MuJoCo's accelerations overflow.
std::string exploding_vehicle() {
  std::string mjcf = read_file(data_path("models/vehicle.xml"));
  const std::string motor = "gear=\"1\" ctrllimited=\"true\" ctrlrange=\"-1000 1000\"";
  int replaced = 0;
  for (size_t at = mjcf.find(motor); at != std::string::npos; at = mjcf.find(motor, at), ++replaced)
    mjcf.replace(at, 8, "gear=\"1e12\"");
  EXPECT_EQ(replaced, 4) << "models/vehicle.xml changed: update the drive motors this test gears up";
  return mjcf;
}

TEST(FaultContainment, PhysicsBlowUpEndsAsSimUnstable) {
  const ControllerRegistry registry = test_registry();
  EvalConfig config;
  config.controller = "full-throttle";
  config.suite = write_tiny_suite().string();
  config.routes = 2;
  config.repeats = 2;
  config.jobs = 2;
  config.progress = false;
  config.episode.world.vehicle_mjcf = exploding_vehicle();
  const EvalResult result = run_evaluation(config, registry);
  ASSERT_EQ(result.records.size(), 4u);
  for (const EpisodeRecord& r : result.records) {
    EXPECT_EQ(r.outcome, Outcome::sim_unstable) << r.route << ": " << outcome_name(r.outcome) << " " << r.detail;
    EXPECT_FALSE(r.detail.empty());
    EXPECT_LT(r.duration_s, 1.0) << "the episode should end when the physics does";
  }
}

TEST(FaultContainment, NonFiniteStateEndsAsSimUnstable) {
  const Suite suite = load_suite(write_tiny_suite().string());
  const auto terrain = std::make_shared<const Terrain>(generate_terrain(suite.routes[0].terrain));
  auto controller = std::make_shared<FullThrottleController>();
  int steps = 0;
  // the observer sees the live World between steps; poisoning a velocity there is what a solver
  // blow-up does between two substeps
  const StepObserver poison = [&](const World& world, const Observation&, const Action&, const Controller&) {
    if (++steps == 3) const_cast<mjData*>(world.data())->qvel[0] = std::numeric_limits<double>::quiet_NaN();
  };
  const EpisodeRecord r = run_episode(suite.routes[0], terrain, controller, 7, {}, poison);
  EXPECT_EQ(r.outcome, Outcome::sim_unstable) << outcome_name(r.outcome) << " " << r.detail;
  EXPECT_EQ(r.decisions, 4);
  EXPECT_FALSE(r.detail.empty());
}


// A decision that never returns ends its episode at the limit; the episode thread moves on and the
// stuck call keeps its controller alive on the abandoned thread until it returns.
TEST(FaultContainment, DecisionThatNeverReturnsEndsAsTimeout) {
  const int baseline = stuck_decision_threads();
  hang_gate().set(false);
  const Suite suite = load_suite(write_tiny_suite().string());
  const auto terrain = std::make_shared<const Terrain>(generate_terrain(suite.routes[0].terrain));
  EpisodeOptions options;
  options.decision_time_limit_s = 0.3;
  const auto t0 = std::chrono::steady_clock::now();
  const EpisodeRecord r = run_episode(suite.routes[0], terrain, std::make_shared<HangingController>(), 3, options);
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.outcome, Outcome::controller_timeout) << outcome_name(r.outcome) << " " << r.detail;
  EXPECT_EQ(r.detail, "decision did not return within the limit 0.3 s (its thread was abandoned)");
  EXPECT_EQ(r.decisions, 3);
  EXPECT_GE(waited, 0.3);
  EXPECT_EQ(stuck_decision_threads(), baseline + 1);
  EXPECT_EQ(hang_gate().inside.load(), 1);
  hang_gate().set(true);  // the late return finds nobody waiting and its thread exits
  expect_stuck_threads_drain(baseline);
}

// A controller that hangs on every route: after kMaxStuckDecisions abandoned threads the run stops
// with an error naming the cause, keeps every finished episode, and --resume completes it once the
// controller behaves.
TEST(FaultContainment, ControllerHangingEverywhereStopsTheRunAndResumeCompletesIt) {
  ASSERT_EQ(stuck_decision_threads(), 0);
  hang_gate().set(false);
  const ControllerRegistry registry = test_registry();
  const fs::path out = fs::path(OFFROAD_TEST_TMP) / "fault-hang";
  fs::remove_all(out);
  EvalConfig config;
  config.controller = "hanging";
  config.suite = write_tiny_suite().string();
  config.repeats = 2;  // 16 episodes: more than the stuck limit
  config.jobs = 2;
  config.progress = false;
  config.out_dir = out;
  config.episode.decision_time_limit_s = 0.1;
  try {
    run_evaluation(config, registry);
    FAIL() << "a controller hanging on every episode should stop the run";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("have not returned past their time limit"), std::string::npos) << what;
    EXPECT_NE(what.find("--resume continues"), std::string::npos) << what;
  }
  // two workers can each start an episode while the count is one short of the limit
  EXPECT_GE(stuck_decision_threads(), kMaxStuckDecisions);
  EXPECT_LE(stuck_decision_threads(), kMaxStuckDecisions + 1);
  const EpisodeLog log = read_episode_log(out / "episodes.jsonl");
  EXPECT_EQ(static_cast<int>(log.records.size()), stuck_decision_threads());
  for (const EpisodeRecord& r : log.records) EXPECT_EQ(r.outcome, Outcome::controller_timeout) << r.detail;
  const nlohmann::json summary = JsonDocument::load(out / "summary.json").json();
  EXPECT_TRUE(summary.value("partial", false)) << summary.dump();

  hang_gate().set(true);
  expect_stuck_threads_drain(0);
  config.resume = true;
  const EvalResult resumed = run_evaluation(config, registry);
  ASSERT_EQ(resumed.records.size(), 16u);
  int timeouts = 0;
  for (const EpisodeRecord& r : resumed.records) timeouts += r.outcome == Outcome::controller_timeout;
  EXPECT_EQ(timeouts, static_cast<int>(log.records.size()));  // the rest ran with the gate open
  EXPECT_FALSE(resumed.partial);
}

}  // namespace
}  // namespace offroad
