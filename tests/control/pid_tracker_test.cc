// The PID tracker (src/control) in closed loop with a kinematic bicycle: it converges onto its path,
// holds its cruise speed, slows before a tight corner and stops at the end of the path. The MuJoCo
// vehicle is exercised by the `pid` controller's tests in tests/harness; here the loop is exact and
// fast, so the assertions can be tight.
#include "control/pid_tracker.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace offroad {
namespace {

constexpr double kDt = 0.1;

/// A kinematic bicycle at the vehicle's wheelbase, steering angle and acceleration limits, with the
/// sign conventions of offroad::Action (steer + is left, throttle - brakes).
struct Bicycle {
  VehicleInfo info;
  VehicleState state;

  void step(const Action& a) {
    const double delta = a.steer * info.max_steer_angle;
    const double accel = a.throttle >= 0 ? a.throttle * info.max_acceleration : a.throttle * info.max_deceleration;
    state.speed = std::clamp(state.speed + accel * kDt, 0.0, info.max_speed);
    state.pose.yaw += state.speed / info.wheelbase * std::tan(delta) * kDt;
    state.pose.x += state.speed * std::cos(state.pose.yaw) * kDt;
    state.pose.y += state.speed * std::sin(state.pose.yaw) * kDt;
    state.time += kDt;
  }
};

PidTracker make_tracker(const VehicleInfo& info) {
  Parameters params;
  PidTracker::declare(params);
  PidTracker tracker;
  tracker.configure(params);
  tracker.reset(info, kDt);
  return tracker;
}

std::vector<Vec2> straight_path(double length) {
  std::vector<Vec2> path;
  for (double x = 0; x <= length; x += 2.0) path.push_back({x, 0.0});
  return path;
}

TEST(PidTracker, ConvergesOntoItsPathFromAnOffset) {
  Bicycle car;
  car.state.pose = {0.0, 4.0, 0.3};  // 4 m left of the path, heading away from it
  PidTracker tracker = make_tracker(car.info);
  tracker.set_path(straight_path(400));
  double worst_late = 0;
  for (int i = 0; i < 300; ++i) {
    const Action a = tracker.track(car.state);
    ASSERT_TRUE(std::abs(a.steer) <= 1.0 && std::abs(a.throttle) <= 1.0) << "step " << i;
    car.step(a);
    if (car.state.pose.x > 60) worst_late = std::max(worst_late, std::abs(car.state.pose.y));
  }
  EXPECT_GT(car.state.pose.x, 60);  // it made progress along the path
  EXPECT_LT(worst_late, 0.3) << "cross-track error after 60 m";
}

TEST(PidTracker, HoldsTheCruiseSpeedOnAStraight) {
  Bicycle car;
  PidTracker tracker = make_tracker(car.info);
  tracker.set_path(straight_path(400));
  for (int i = 0; i < 250; ++i) car.step(tracker.track(car.state));
  EXPECT_NEAR(car.state.speed, 6.0, 0.3);  // the default tracker_cruise_speed
  // an explicit target speed (what a planner asks for) replaces the cruise speed
  for (int i = 0; i < 250; ++i) car.step(tracker.track(car.state, 9.0));
  EXPECT_NEAR(car.state.speed, 9.0, 0.4);
}

TEST(PidTracker, SlowsBeforeATightCornerAndTurnsIt) {
  // 100 m east, then a 90-degree corner of radius 8 m, then north
  std::vector<Vec2> path = straight_path(100);
  for (int k = 1; k <= 12; ++k) {
    const double t = k * (M_PI / 2) / 12;
    path.push_back({100 + 8 * std::sin(t), 8 - 8 * std::cos(t)});
  }
  for (double y = 10; y <= 120; y += 2.0) path.push_back({108, y});
  Bicycle car;
  PidTracker tracker = make_tracker(car.info);
  tracker.set_path(path);
  double speed_on_straight = 0, speed_in_corner = 1e9, worst_error_after = 0;
  for (int i = 0; i < 600; ++i) {
    car.step(tracker.track(car.state, 12.0));
    const Vec2 p = car.state.pose.position();
    if (p.x > 50 && p.x < 60 && p.y < 1) speed_on_straight = car.state.speed;
    if (p.x > 100 && p.y < 8) speed_in_corner = std::min(speed_in_corner, car.state.speed);
    if (p.y > 40 && p.y < 100) worst_error_after = std::max(worst_error_after, std::abs(p.x - 108));
  }
  EXPECT_GT(speed_on_straight, 10.0);
  // the lateral-acceleration limit (2 m/s^2 on radius 8 m: 4 m/s) bounds the corner speed
  EXPECT_LT(speed_in_corner, 6.0);
  EXPECT_GT(car.state.pose.y, 100) << "the car turned the corner and drove on north";
  EXPECT_LT(worst_error_after, 0.5);
}

TEST(PidTracker, SlowsTowardsTheEndOfItsPath) {
  Bicycle car;
  PidTracker tracker = make_tracker(car.info);
  tracker.set_path(straight_path(60));
  double speed_midway = 0, speed_near_end = 0;
  for (int i = 0; i < 200 && car.state.pose.x < 58; ++i) {
    car.step(tracker.track(car.state));
    if (car.state.pose.x < 30) speed_midway = car.state.speed;
    speed_near_end = car.state.speed;
  }
  EXPECT_NEAR(speed_midway, 6.0, 0.5);
  // the braking profile asks for sqrt(2 * 1.5 m/s^2 * d) + 1 m/s at d metres from the end (3.4 m/s
  // at 2 m); the speed loop lags it by about a metre per second
  EXPECT_LT(speed_near_end, 5.0);
  EXPECT_GE(speed_near_end, 1.5);  // but not below the creep speed that still reaches the goal
}

TEST(PidTracker, BrakesWhenTooFastButNeverReversesFromRest) {
  Bicycle car;
  PidTracker tracker = make_tracker(car.info);
  tracker.set_path(straight_path(100));
  car.state.speed = 3.0;
  EXPECT_LT(tracker.track(car.state, 0.0).throttle, 0.0);
  car.state.speed = 0.3;  // nearly at rest: a negative throttle would reverse
  EXPECT_EQ(tracker.track(car.state, 0.0).throttle, 0.0);
}

TEST(PidTracker, WithoutAPathItBrakes) {
  Bicycle car;
  car.state.speed = 5;
  PidTracker tracker = make_tracker(car.info);
  const Action a = tracker.track(car.state);
  EXPECT_EQ(a.steer, 0.0);
  EXPECT_EQ(a.throttle, -1.0);
}

}  // namespace
}  // namespace offroad
