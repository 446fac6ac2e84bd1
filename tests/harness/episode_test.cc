// run_episode and the action contract (Controller::act): an out-of-range decision reaches the World,
// the StepObserver and the next observation clamped, and a non-finite one ends the episode as
// controller_error, with or without a decision limit (the watchdog's thread).
#include "harness/episode.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "../short_suite.h"
#include "terrain/generator.h"

namespace offroad {
namespace {

// Decides a fixed action and keeps the previous_action of every observation it is given.
class FixedAction : public Controller {
 public:
  explicit FixedAction(Action action) : action_(action) {}
  std::string name() const override { return "fixed"; }
  ObservationSpec observation_spec() const override { return {}; }
  void reset(const EpisodeContext&) override { seen_.clear(); }
  const std::vector<Action>& previous_actions_seen() const { return seen_; }

 protected:
  Action decide(const Observation& observation) override {
    seen_.push_back(observation.previous_action);
    return action_;
  }

 private:
  Action action_;
  std::vector<Action> seen_;
};

struct Drive {
  EpisodeRecord record;
  std::vector<Action> observed;      // the StepObserver's actions
  std::vector<Action> applied;       // the World's previous_action() after each step
  std::vector<Action> seen;          // the controller's observations' previous_action
};

Drive drive(Action action, double decision_limit_s = 0.0) {
  const Route route = test::short_suite({}).routes.at(0);
  auto terrain = std::make_shared<const Terrain>(generate_terrain(route.terrain));
  auto controller = std::make_shared<FixedAction>(action);
  EpisodeOptions options;
  options.decision_time_limit_s = decision_limit_s;
  Drive d;
  d.record = run_episode(route, terrain, controller, 7, options,
                         [&](const World& world, const Observation&, const Action& a, const Controller&) {
                           d.observed.push_back(a);
                           d.applied.push_back(world.previous_action());
                         });
  d.seen = controller->previous_actions_seen();
  return d;
}

void expect_action(const Action& a, double steer, double throttle, const char* what, size_t step) {
  EXPECT_EQ(a.steer, steer) << what << " at step " << step;
  EXPECT_EQ(a.throttle, throttle) << what << " at step " << step;
}

TEST(EpisodeActionContract, AnOutOfRangeActionIsClampedOnceForTheWorldTheObserverAndTheObservation) {
  const Drive d = drive({3.0, -0.25});  // steer beyond full left; a legal throttle is left alone
  ASSERT_FALSE(is_fault_outcome(d.record.outcome)) << outcome_name(d.record.outcome) << " " << d.record.detail;
  ASSERT_GT(d.observed.size(), 5u);
  ASSERT_EQ(d.observed.size(), d.applied.size());
  for (size_t k = 0; k < d.observed.size(); ++k) {
    expect_action(d.observed[k], 1.0, -0.25, "the observer's action", k);
    expect_action(d.applied[k], 1.0, -0.25, "the World's applied action", k);
  }
  ASSERT_EQ(d.seen.size(), static_cast<size_t>(d.record.decisions));
  expect_action(d.seen[0], 0.0, 0.0, "the first observation's previous action", 0);
  for (size_t k = 1; k < d.seen.size(); ++k) expect_action(d.seen[k], 1.0, -0.25, "the observation's previous action", k);
}

TEST(EpisodeActionContract, TheWorldRefusesAnActionOutsideTheContract) {
  // nothing between Controller::act and the World clamps again: an unclamped action is a bug
  const Route route = test::short_suite({}).routes.at(0);
  World world(route, std::make_shared<const Terrain>(generate_terrain(route.terrain)));
  world.reset(1);
  EXPECT_THROW(world.step({1.5, 0.0}), std::logic_error);
  EXPECT_THROW(world.step({0.0, std::numeric_limits<double>::quiet_NaN()}), std::logic_error);
  EXPECT_EQ(world.step({1.0, -1.0}).outcome, Outcome::none);
}

TEST(EpisodeActionContract, ANonFiniteActionIsAControllerErrorAtTheFirstDecision) {
  for (double limit : {0.0, 10.0}) {  // on the episode's thread, and on the watchdog's
    for (Action bad : {Action{std::numeric_limits<double>::quiet_NaN(), 0.0},
                       Action{0.5, std::numeric_limits<double>::infinity()}}) {
      const Drive d = drive(bad, limit);
      const std::string where = "limit " + std::to_string(limit) + ", steer " + std::to_string(bad.steer);
      EXPECT_EQ(d.record.outcome, Outcome::controller_error) << where;
      EXPECT_EQ(d.record.detail, "non-finite action (steer " + std::to_string(bad.steer) + ", throttle " +
                                     std::to_string(bad.throttle) + ")")
          << where;
      EXPECT_EQ(d.record.decisions, 1) << where;
      EXPECT_TRUE(d.observed.empty()) << where << ": the World was stepped";
      EXPECT_EQ(d.record.distance_m, 0.0) << where;
    }
  }
}

}  // namespace
}  // namespace offroad
