// A complete offroad-bench controller plugin: pure pursuit over sparse waypoints.
//
// The waypoints are the route's reference path resampled every `waypoint_spacing` metres, the way a
// global planner hands a vehicle a few far-apart goals. Each step the controller steers along the
// circular arc through a look-ahead point on the straight segments between them, and slows down
// for the arc's curvature. Build it with the CMakeLists.txt beside this file (docs/plugins.md).
#include <algorithm>
#include <cmath>
#include <memory>

#include <offroad/controller.h>
#include <offroad/registry.h>

namespace {

class PurePursuit : public offroad::Controller {
 public:
  PurePursuit() {
    mutable_parameters().number("waypoint_spacing", 20.0, 2.0, 200.0, "metres between the sparse waypoints")
        .number("lookahead_min", 5.0, 1.0, 50.0, "shortest look-ahead distance, metres")
        .number("lookahead_time", 0.8, 0.0, 5.0, "look-ahead distance per m/s of speed, seconds")
        .number("cruise_speed", 6.0, 0.5, 15.0, "target speed on straight ground, m/s")
        .number("lateral_accel", 2.0, 0.2, 8.0, "lateral acceleration the speed is limited to, m/s^2")
        .number("speed_gain", 0.4, 0.0, 5.0, "throttle per m/s of speed error");
  }

  std::string name() const override { return "pure-pursuit"; }
  // pose and speed are always provided; nothing extra is needed
  offroad::ObservationSpec observation_spec() const override { return {}; }

  void reset(const offroad::EpisodeContext& context) override {
    vehicle_ = context.vehicle;
    const offroad::Polyline reference(context.route->reference_path);
    const double spacing = parameters().get_number("waypoint_spacing");
    const int count = static_cast<int>(std::ceil(reference.length() / spacing)) + 1;
    std::vector<offroad::Vec2> waypoints = reference.resample(0.0, spacing, count);
    waypoints.push_back(context.route->goal);
    path_ = offroad::Polyline(std::move(waypoints));
    progress_ = 0.0;
  }

  // drawn into `offroad render` videos: the waypoints and the point being pursued
  offroad::PlanView plan_view() const override { return {path_.points(), {target_}}; }

 protected:
  offroad::Action decide(const offroad::Observation& observation) override {
    const offroad::VehicleState& s = observation.state;
    // progress only moves forward, and only within reach, so a looping route cannot skip ahead
    progress_ = path_.project(s.pose.position(), progress_, progress_ + 20.0);
    const double lookahead = std::max(parameters().get_number("lookahead_min"),
                                      parameters().get_number("lookahead_time") * std::abs(s.speed));
    target_ = path_.point_at(progress_ + lookahead);
    const offroad::Vec2 local = s.pose.to_local(target_);
    const double distance2 = std::max(local.dot(local), 1e-6);
    const double curvature = 2.0 * local.y / distance2;  // the arc through the vehicle and the target
    const double steer_angle = std::atan(vehicle_.wheelbase * curvature);

    const double corner_speed = std::sqrt(parameters().get_number("lateral_accel") / std::max(std::abs(curvature), 1e-3));
    const double target_speed = std::min(parameters().get_number("cruise_speed"), corner_speed);
    offroad::Action action;
    // act() clamps what decide() returns to [-1, 1]
    action.steer = steer_angle / vehicle_.max_steer_angle;
    action.throttle = parameters().get_number("speed_gain") * (target_speed - s.speed);
    return action;
  }

 private:
  offroad::VehicleInfo vehicle_;
  offroad::Polyline path_;
  double progress_ = 0.0;
  offroad::Vec2 target_;
};

}  // namespace

OFFROAD_PLUGIN(registry) {
  registry.add({"pure-pursuit", "pure pursuit over sparse waypoints of the reference path (example plugin)",
                [] { return std::make_unique<PurePursuit>(); }});
}
