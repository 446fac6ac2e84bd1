#include "control/pid_tracker.h"

#include <algorithm>
#include <cmath>

namespace offroad {

void PidTracker::declare(Parameters& p) {
  p.number("tracker_lookahead_min", 4.0, 0.5, 50.0, "shortest look-ahead distance, m")
      .number("tracker_lookahead_time", 0.6, 0.0, 5.0, "look-ahead distance per m/s of speed, s")
      .number("tracker_heading_gain", 1.0, 0.0, 10.0, "steer per radian of heading error to the look-ahead point")
      .number("tracker_crosstrack_gain", 0.15, 0.0, 5.0, "steer per metre of cross-track error (Stanley term)")
      .number("tracker_speed_kp", 0.4, 0.0, 10.0, "throttle per m/s of speed error")
      .number("tracker_speed_ki", 0.05, 0.0, 10.0, "throttle per m/s*s of integrated speed error")
      .number("tracker_speed_kd", 0.0, 0.0, 10.0, "throttle per m/s^2 of speed-error rate")
      .number("tracker_cruise_speed", 6.0, 0.0, 15.0, "target speed on straight path, m/s")
      .number("tracker_lateral_accel", 2.0, 0.1, 10.0, "curvature speed limit: max v^2 * kappa, m/s^2");
}

void PidTracker::configure(const Parameters& p) {
  lookahead_min_ = p.get_number("tracker_lookahead_min");
  lookahead_time_ = p.get_number("tracker_lookahead_time");
  heading_gain_ = p.get_number("tracker_heading_gain");
  crosstrack_gain_ = p.get_number("tracker_crosstrack_gain");
  speed_kp_ = p.get_number("tracker_speed_kp");
  speed_ki_ = p.get_number("tracker_speed_ki");
  speed_kd_ = p.get_number("tracker_speed_kd");
  cruise_speed_ = p.get_number("tracker_cruise_speed");
  lateral_accel_limit_ = p.get_number("tracker_lateral_accel");
}

void PidTracker::reset(const VehicleInfo& vehicle, double control_dt) {
  vehicle_ = vehicle;
  dt_ = control_dt;
  path_ = Polyline();
  progress_ = 0.0;
  fresh_path_ = true;
  speed_integral_ = 0.0;
  last_speed_error_ = 0.0;
}

void PidTracker::set_path(std::vector<Vec2> path) {
  path_ = Polyline(std::move(path));
  fresh_path_ = true;
}

Action PidTracker::track(const VehicleState& state, double target_speed) {
  if (path_.empty()) return {0.0, -1.0};
  const Vec2 position = state.pose.position();
  // progress only moves forward along a path, within a window, so a path that loops back near the
  // vehicle cannot capture it
  if (fresh_path_) {
    progress_ = path_.project(position);
    fresh_path_ = false;
  } else {
    progress_ = path_.project(position, progress_ - 2.0, progress_ + 20.0);
  }
  const double speed = std::max(0.0, state.speed);
  const double lookahead = lookahead_min_ + lookahead_time_ * speed;
  lookahead_ = path_.point_at(progress_ + lookahead);

  // steering: pure-pursuit curvature to the look-ahead point, plus a Stanley-like cross-track term
  const Vec2 local = state.pose.to_local(lookahead_);
  const double heading_error = std::atan2(local.y, std::max(local.x, 1e-3));
  const double distance = std::max(local.norm(), 1e-3);
  const double curvature = 2.0 * local.y / (distance * distance);
  const double pursuit_angle = std::atan(vehicle_.wheelbase * curvature);
  const double crosstrack = path_.tangent_at(progress_).cross(position - path_.point_at(progress_));
  double angle = heading_gain_ * pursuit_angle - crosstrack_gain_ * std::atan(crosstrack / (1.0 + speed));
  // a look-ahead point behind the vehicle: turn towards it as hard as possible
  if (std::abs(heading_error) > M_PI / 2 - 1e-3) angle = std::copysign(vehicle_.max_steer_angle, local.y);
  const double steer = std::clamp(angle / vehicle_.max_steer_angle, -1.0, 1.0);

  // speed: cruise, limited by the sharpest curvature in the next stretch and by the distance left
  double v_target = target_speed >= 0 ? target_speed : cruise_speed_;
  const double preview = 5.0 + 2.0 * speed;
  for (double s = 0.0; s <= preview; s += 2.0) {
    const Vec2 a = path_.point_at(progress_ + s), b = path_.point_at(progress_ + s + 3.0),
               c = path_.point_at(progress_ + s + 6.0);
    const double ab = (b - a).norm(), bc = (c - b).norm(), ca = (a - c).norm();
    const double area2 = std::abs((b - a).cross(c - a));
    if (ab > 0.5 && bc > 0.5 && ca > 0.5) {
      const double kappa = 2.0 * area2 / (ab * bc * ca);
      if (kappa > 1e-6) v_target = std::min(v_target, std::sqrt(lateral_accel_limit_ / kappa));
    }
  }
  const double remaining = path_.length() - progress_;
  v_target = std::min(v_target, std::sqrt(2.0 * 1.5 * std::max(remaining, 0.0)) + 1.0);
  v_target = std::max(v_target, std::min(1.5, target_speed >= 0 ? target_speed : cruise_speed_));

  const double error = v_target - state.speed;
  speed_integral_ = std::clamp(speed_integral_ + error * dt_, -5.0, 5.0);
  const double derivative = (error - last_speed_error_) / dt_;
  last_speed_error_ = error;
  double throttle = speed_kp_ * error + speed_ki_ * speed_integral_ + speed_kd_ * derivative;
  // on a downhill the integral would wind up against gravity; braking uses the same signal
  throttle = std::clamp(throttle, -1.0, 1.0);
  if (state.speed < 0.5 && throttle < 0) throttle = 0.0;  // never start reversing from a stop
  return {steer, throttle};
}

}  // namespace offroad
