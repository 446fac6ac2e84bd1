// The end-of-step outcome rules (sim/outcomes.h) on hand-made vehicle states: each rule, the
// precedence between them, and the stuck window's history.
#include "sim/outcomes.h"

#include <gtest/gtest.h>

#include <cmath>

namespace offroad {
namespace {

TEST(Outcome, NamesRoundTrip) {
  for (Outcome o : {Outcome::success, Outcome::timeout, Outcome::rollover, Outcome::stuck, Outcome::damage,
                    Outcome::out_of_bounds, Outcome::sim_unstable, Outcome::controller_error,
                    Outcome::controller_timeout}) {
    ASSERT_TRUE(outcome_from_name(outcome_name(o)).has_value());
    EXPECT_EQ(*outcome_from_name(outcome_name(o)), o);
  }
  EXPECT_STREQ(outcome_name(Outcome::out_of_bounds), "out_of_bounds");
  EXPECT_FALSE(outcome_from_name("crashed").has_value());
}

TEST(Outcome, FaultsAreTheControllersAndTheSimulations) {
  EXPECT_TRUE(is_fault_outcome(Outcome::controller_error));
  EXPECT_TRUE(is_fault_outcome(Outcome::controller_timeout));
  EXPECT_TRUE(is_fault_outcome(Outcome::sim_unstable));
  for (Outcome o : {Outcome::success, Outcome::timeout, Outcome::rollover, Outcome::stuck, Outcome::damage,
                    Outcome::out_of_bounds})
    EXPECT_FALSE(is_fault_outcome(o)) << outcome_name(o);
}

// A 100 m x 100 m map from (0, 0); the route ends at (80, 50) with a 5 m goal radius and 60 s.
struct Fixture {
  Route route;
  Heightmap map;
  OutcomeRules::Limits limits{1.2, 15.0, 1.0, 2.0};
  Fixture() {
    route.goal = {80, 50};
    route.goal_radius = 5.0;
    route.time_limit_s = 60.0;
    map.nx = map.ny = 101;
    map.cell = 1.0;
    map.z.assign(101 * 101, 0.0f);
  }
};

// Upright and in the middle of the map, far from the goal, at `time` with `progress`.
VehicleAfterStep driving(double time, double progress) { return {time, {50, 50}, 0.0, 0.0, 1.0, progress}; }

TEST(OutcomeRules, AnUprightVehicleOnTheMapBeforeTheLimitDrivesOn) {
  Fixture f;
  OutcomeRules rules(f.route, f.map, f.limits);
  rules.reset(0.0);
  for (int k = 1; k <= 100; ++k) {
    const Judgement j = rules.judge(driving(0.1 * k, 0.5 * k));
    ASSERT_EQ(j.outcome, Outcome::none) << "step " << k << ": " << outcome_name(j.outcome) << " " << j.detail;
    EXPECT_TRUE(j.detail.empty());
  }
}

TEST(OutcomeRules, RolloverPastTheAngleOrUpsideDownNamesTheAngles) {
  Fixture f;
  OutcomeRules rules(f.route, f.map, f.limits);
  rules.reset(0.0);
  VehicleAfterStep v = driving(1.0, 5.0);
  v.roll = 1.25;  // 71.6 deg
  v.pitch = -0.1;
  Judgement j = rules.judge(v);
  EXPECT_EQ(j.outcome, Outcome::rollover);
  EXPECT_EQ(j.detail, "roll 72 deg, pitch -6 deg");
  v.pitch = -1.21;
  v.roll = 0.0;
  EXPECT_EQ(rules.judge(v).outcome, Outcome::rollover);
  v.pitch = 0.0;
  v.up_z = 0.29;  // tipped past 73 deg without roll or pitch reading so (e.g. on its side at yaw)
  EXPECT_EQ(rules.judge(v).outcome, Outcome::rollover);
  v.up_z = 0.31;
  v.roll = 1.19;
  EXPECT_EQ(rules.judge(v).outcome, Outcome::none);
}

TEST(OutcomeRules, OutOfBoundsWithinTheEdgeMarginNamesThePosition) {
  Fixture f;
  OutcomeRules rules(f.route, f.map, f.limits);
  rules.reset(0.0);
  VehicleAfterStep v = driving(1.0, 5.0);
  v.position = {98.4, 50.2};  // the map ends at x = 100, the margin is 2 m
  Judgement j = rules.judge(v);
  EXPECT_EQ(j.outcome, Outcome::out_of_bounds);
  EXPECT_EQ(j.detail, "at (98, 50)");
  v.position = {97.9, 50.0};
  EXPECT_EQ(rules.judge(v).outcome, Outcome::none);
  for (Vec2 p : {Vec2{1.9, 50}, Vec2{50, 1.9}, Vec2{50, 98.1}}) {
    v.position = p;
    EXPECT_EQ(rules.judge(v).outcome, Outcome::out_of_bounds) << p.x << ", " << p.y;
  }
}

TEST(OutcomeRules, SuccessInsideTheGoalRadius) {
  Fixture f;
  OutcomeRules rules(f.route, f.map, f.limits);
  rules.reset(0.0);
  VehicleAfterStep v = driving(10.0, 40.0);
  v.position = {84.9, 50.0};
  const Judgement j = rules.judge(v);
  EXPECT_EQ(j.outcome, Outcome::success);
  EXPECT_TRUE(j.detail.empty());
  v.position = {85.1, 50.0};
  EXPECT_EQ(rules.judge(v).outcome, Outcome::none);
}

TEST(OutcomeRules, PrecedenceIsRolloverOutOfBoundsSuccessStuckTimeout) {
  Fixture f;
  f.route.goal = {99, 50};  // a goal inside the edge margin: out_of_bounds comes first
  OutcomeRules rules(f.route, f.map, f.limits);
  rules.reset(0.0);
  VehicleAfterStep v{70.0, {99, 50}, 1.3, 0.0, 1.0, 0.0};  // past the time limit, no progress
  EXPECT_EQ(rules.judge(v).outcome, Outcome::rollover);
  v.roll = 0.0;
  EXPECT_EQ(rules.judge(v).outcome, Outcome::out_of_bounds);
  f.route.goal = {50, 50};
  v.position = {50, 50};
  EXPECT_EQ(rules.judge(v).outcome, Outcome::success);
  v.position = {30, 30};
  EXPECT_EQ(rules.judge(v).outcome, Outcome::stuck);  // no progress in the 15 s before t = 70
}

TEST(OutcomeRules, StuckAfterAWindowWithoutProgressNamesIt) {
  Fixture f;
  OutcomeRules rules(f.route, f.map, f.limits);
  rules.reset(2.0);
  // 0.4 m in the first 15 s: not judged before the window has passed
  for (int k = 1; k < 150; ++k) ASSERT_EQ(rules.judge(driving(0.1 * k, 2.0 + 0.4 * k / 150)).outcome, Outcome::none) << k;
  const Judgement j = rules.judge(driving(15.0, 2.4));
  EXPECT_EQ(j.outcome, Outcome::stuck);
  EXPECT_EQ(j.detail, "progress 0.4 m in 15 s");
}

TEST(OutcomeRules, TheStuckWindowSlidesAndResetForgetsIt) {
  Fixture f;
  OutcomeRules rules(f.route, f.map, f.limits);
  rules.reset(0.0);
  // 10 m in the first 10 s, then standing: stuck once the window holds no progress of 1 m
  double t = 0.0;
  Outcome outcome = Outcome::none;
  while (outcome == Outcome::none && t < 40.0) {
    t += 0.1;
    outcome = rules.judge(driving(t, std::min(t, 10.0))).outcome;
  }
  EXPECT_EQ(outcome, Outcome::stuck);
  EXPECT_GT(t, 23.9);  // the window (15 s) after the last metre began, at 9 s
  EXPECT_LT(t, 24.3);
  rules.reset(0.0);
  EXPECT_EQ(rules.judge(driving(0.1, 0.0)).outcome, Outcome::none);
}

TEST(OutcomeRules, TimeoutAtTheRoutesLimit) {
  Fixture f;
  OutcomeRules rules(f.route, f.map, f.limits);
  rules.reset(0.0);
  for (int k = 1; k < 600; ++k) ASSERT_EQ(rules.judge(driving(0.1 * k, 0.1 * k)).outcome, Outcome::none) << k;
  // 600 steps of 0.1 s accumulate to just under 60 in floating point: still the limit
  double t = 0.0;
  for (int k = 0; k < 600; ++k) t += 0.1;
  const Judgement j = rules.judge(driving(t, 60.0));
  EXPECT_EQ(j.outcome, Outcome::timeout);
  EXPECT_TRUE(j.detail.empty());
}

}  // namespace
}  // namespace offroad
