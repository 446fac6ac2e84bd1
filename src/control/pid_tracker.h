// The PID path tracker under every model-based planner (and the `pid` / `straight` baselines):
// steering from the heading and cross-track error to a look-ahead point on the path, throttle and
// brake from the speed error, with the target speed lowered on tight curvature ahead.
#pragma once

#include <vector>

#include "offroad/controller.h"
#include "offroad/geometry.h"
#include "offroad/observation.h"
#include "offroad/parameters.h"

namespace offroad {

class PidTracker {
 public:
  /// Declares the tracker's parameters (prefix "tracker_") into `params`.
  static void declare(Parameters& params);
  /// Reads the declared parameters.
  void configure(const Parameters& params);
  /// Starts an episode.
  void reset(const VehicleInfo& vehicle, double control_dt);
  /// Replaces the path to follow (world frame, at least one point). Progress restarts at the point
  /// of the new path nearest the vehicle.
  void set_path(std::vector<Vec2> path);
  const Polyline& path() const { return path_; }
  /// One control step towards the path at up to `target_speed` m/s (the parameter if negative).
  Action track(const VehicleState& state, double target_speed = -1.0);
  /// The look-ahead point chosen by the last track() call (for drawing).
  Vec2 lookahead_point() const { return lookahead_; }

 private:
  VehicleInfo vehicle_;
  double dt_ = 0.1;
  Polyline path_;
  double progress_ = 0.0;
  bool fresh_path_ = true;
  double speed_integral_ = 0.0, last_speed_error_ = 0.0;
  Vec2 lookahead_;
  // gains
  double lookahead_min_ = 4.0, lookahead_time_ = 0.6, heading_gain_ = 1.0, crosstrack_gain_ = 0.15,
         speed_kp_ = 0.5, speed_ki_ = 0.05, speed_kd_ = 0.0, cruise_speed_ = 6.0, lateral_accel_limit_ = 2.0;
};

}  // namespace offroad
