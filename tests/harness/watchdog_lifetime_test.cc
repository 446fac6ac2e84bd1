// A decision the watchdog abandons goes on running after its episode has ended, so what the
// controller's EpisodeContext points into (the route, the terrain) must outlive the episode's World.
// It did not: a planner reading its route in a late act() read freed memory (a segfault seen once
// in `eval --controller mppi-s+pid --decision-limit 0.000001`; AddressSanitizer reports it always).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "harness/decision_watchdog.h"
#include "harness/episode.h"
#include "short_suite.h"
#include "terrain/generator.h"

namespace offroad {
namespace {

// Sleeps past the decision limit, then reads the route and terrain it was given in reset().
class LateReader : public Controller {
 public:
  explicit LateReader(std::atomic<int>* verdict) : verdict_(verdict) {}
  std::string name() const override { return "late-reader"; }
  ObservationSpec observation_spec() const override { return {}; }
  void reset(const EpisodeContext& context) override {
    context_ = context;
    id_ = context.route->id;
    points_ = context.route->reference_path.size();
    cells_ = context.terrain->heightmap.z.size();
  }
  Action decide(const Observation&) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(400));  // the episode ends meanwhile
    const bool intact = context_.route->id == id_ && context_.route->reference_path.size() == points_ &&
                        context_.terrain->heightmap.z.size() == cells_;
    verdict_->store(intact ? 1 : 2);
    return {0.0, 0.0};
  }

 private:
  std::atomic<int>* verdict_;
  EpisodeContext context_;
  std::string id_;
  size_t points_ = 0, cells_ = 0;
};

// Overwrites the stack below the caller, where run_episode's frame (and its World) was.
[[gnu::noinline]] void clobber_stack() {
  volatile char bytes[256 * 1024];
  for (size_t i = 0; i < sizeof bytes; ++i) bytes[i] = static_cast<char>(0xA5);
}

TEST(DecisionWatchdog, AnAbandonedDecisionStillReadsALiveContext) {
  const Suite suite = load_suite(write_short_suite().string());
  const Route route = suite.routes[0];
  std::atomic<int> verdict{0};
  EpisodeOptions options;
  options.decision_time_limit_s = 0.05;
  {
    auto terrain = std::make_shared<const Terrain>(generate_terrain(route.terrain));
    const EpisodeRecord record =
        run_episode(route, std::move(terrain), std::make_shared<LateReader>(&verdict), 1, options);
    EXPECT_EQ(record.outcome, Outcome::controller_timeout) << record.detail;
  }
  // the episode, its World and the caller's terrain are gone: reuse their memory
  clobber_stack();
  std::vector<std::string> churn;
  for (int i = 0; i < 20000; ++i) churn.emplace_back(64, 'x');
  for (int i = 0; i < 200 && verdict.load() == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(verdict.load(), 1) << "the late decision found its route or terrain freed";
  for (int i = 0; i < 200 && stuck_decision_threads() > 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
}

}  // namespace
}  // namespace offroad
