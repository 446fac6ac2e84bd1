// The completion metric (sim/completion.h) on hand-made trajectories: progress counts only inside the
// corridor around the reference path, the last metres only by the distance to the goal, and 1.0 is
// success's alone.
#include "sim/completion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace offroad {
namespace {

// A straight 100 m route along the x axis to a goal at (100, 0) with a 5 m radius: a 5 m corridor
// and a 10 m goal stretch.
CompletionTracker straight_route() { return CompletionTracker(Polyline({{0, 0}, {50, 0}, {100, 0}}), {100, 0}, 5.0); }

// Feeds the tracker a straight drive from `from` to `to` in steps of at most 0.5 m (a car at 5 m/s
// and 10 Hz), as the World does after each control step.
void drive(CompletionTracker& t, Vec2 from, Vec2 to) {
  const double length = (to - from).norm();
  const int steps = static_cast<int>(std::ceil(length / 0.5));
  for (int i = 1; i <= steps; ++i) t.update(from + (static_cast<double>(i) / steps) * (to - from));
}

// The straight route's tracker after a drive from (0, 0) through `points` in straight legs.
CompletionTracker driven(const std::vector<Vec2>& points) {
  CompletionTracker t = straight_route();
  t.reset({0, 0});
  Vec2 here{0, 0};
  for (const Vec2 p : points) {
    drive(t, here, p);
    here = p;
  }
  return t;
}

TEST(Completion, TheCorridorAndTheGoalStretchFollowTheGoalRadius) {
  const CompletionTracker t = straight_route();
  EXPECT_DOUBLE_EQ(t.path_length(), 100.0);
  EXPECT_DOUBLE_EQ(t.corridor_half_width(), 5.0);
  EXPECT_DOUBLE_EQ(t.goal_stretch(), 10.0);
}

TEST(Completion, AStuckCarHalfWayScoresAHalf) {
  const CompletionTracker t = driven({{50, 0}});
  EXPECT_NEAR(t.corridor_progress(), 50.0, 1e-9);
  EXPECT_NEAR(t.min_goal_distance(), 50.0, 1e-9);
  EXPECT_NEAR(t.completion(Outcome::stuck), 0.5, 1e-9);
  // inside the corridor, off the centre line, counts the same
  EXPECT_NEAR(driven({{0, 4}, {50, 4}}).completion(Outcome::stuck), 0.5, 1e-9);
}

TEST(Completion, APass10mBesideTheGoalDoesNotReachOne) {
  // along the route to 80 m, out to 10 m beside it, past the goal and on
  const CompletionTracker t = driven({{80, 0}, {90, 10}, {120, 10}});
  EXPECT_NEAR(t.min_goal_distance(), 10.0, 1e-9);
  // the corridor was left 5 m beside the route, 85 m along it (the last step inside it a little
  // before); the goal stretch earns nothing
  EXPECT_NEAR(t.corridor_progress(), 85.0, 0.5);
  EXPECT_LE(t.corridor_progress(), 85.0);
  for (Outcome o : {Outcome::stuck, Outcome::out_of_bounds, Outcome::timeout})
    EXPECT_NEAR(t.completion(o), t.corridor_progress() / 100.0, 1e-12);
  // 7.5 m from the goal: half the goal stretch's 10 m of credit
  const CompletionTracker closer = driven({{80, 0}, {80, 7.5}, {100, 7.5}});
  EXPECT_NEAR(closer.min_goal_distance(), 7.5, 1e-9);
  EXPECT_NEAR(closer.corridor_progress(), 80.0, 1e-9);
  EXPECT_NEAR(closer.completion(Outcome::stuck), (80.0 + 10.0 * 0.5) / 100.0, 1e-9);
}

TEST(Completion, ADriveOffTheCorridorParallelToThePathEarnsNoProgress) {
  CompletionTracker t = driven({{0, 8}});  // 8 m beside the start, out of the corridor
  const double left_at = t.corridor_progress();
  EXPECT_NEAR(left_at, 0.0, 1e-9);
  drive(t, {0, 8}, {60, 8});
  EXPECT_EQ(t.corridor_progress(), left_at);
  EXPECT_NEAR(t.completion(Outcome::stuck), 0.0, 1e-9);
  // back on the route the progress is where the car rejoins it
  drive(t, {60, 8}, {60, 0});
  EXPECT_NEAR(t.corridor_progress(), 60.0, 1e-9);
}

TEST(Completion, SuccessAloneScoresOneAndTheScoreNeverFalls) {
  CompletionTracker t = straight_route();
  t.reset({0, 0});
  double last = t.completion(Outcome::none);
  EXPECT_NEAR(last, 0.0, 1e-9);
  for (double x = 0.5; x <= 95.0 + 1e-9; x += 0.5) {
    t.update({x, 0});
    const double now = t.completion(Outcome::none);
    EXPECT_GE(now, last - 1e-12) << x;
    EXPECT_LT(now, 1.0) << x;
    last = now;
  }
  // at the goal radius: success is 1.0, a rollover in the same step is not
  EXPECT_NEAR(t.min_goal_distance(), 5.0, 1e-9);
  EXPECT_EQ(t.completion(Outcome::success), 1.0);
  EXPECT_EQ(t.completion(Outcome::rollover), kFailureCompletionCap);
  // the seam between the corridor and the goal stretch: 90 m along, 10 m from the goal
  EXPECT_NEAR(driven({{90, 0}}).completion(Outcome::timeout), 0.9, 1e-9);
  EXPECT_NEAR(driven({{92.5, 0}}).completion(Outcome::timeout), 0.95, 1e-9);
}

TEST(Completion, ResetStartsAnew) {
  CompletionTracker t = driven({{70, 0}});
  t.reset({0, 0});
  EXPECT_NEAR(t.corridor_progress(), 0.0, 1e-9);
  EXPECT_NEAR(t.min_goal_distance(), 100.0, 1e-9);
  // a start beside the route, out of the corridor, has no progress until it joins it
  t.reset({20, 6});
  EXPECT_EQ(t.corridor_progress(), 0.0);
}

TEST(Completion, ARouteShorterThanItsGoalStretch) {
  // 8 m long with a 5 m radius: the goal stretch is the whole route
  CompletionTracker t(Polyline({{0, 0}, {8, 0}}), {8, 0}, 5.0);
  EXPECT_DOUBLE_EQ(t.goal_stretch(), 8.0);
  t.reset({0, 0});
  EXPECT_NEAR(t.completion(Outcome::stuck), 0.0, 1e-9);
  t.update({1.5, 0});  // 6.5 m from the goal: half way from 8 m to the radius
  EXPECT_NEAR(t.completion(Outcome::stuck), 0.5, 1e-9);
}

}  // namespace
}  // namespace offroad
