// MPPI-s: the global sparse planner. MPPI over the same bicycle model with long time steps (0.5 s x 120
// by default: a minute of driving) from the vehicle towards the goal, seeded by the route's reference
// path through the pure-pursuit prior, emitting waypoints every ~40 m; the caller replans it at a low
// rate (every 10 s or when the vehicle strays from its waypoints).
#pragma once

#include <string>

#include "planning/mppi.h"

namespace offroad {

class SparsePlanner : public MppiPlanner {
 public:
  explicit SparsePlanner(std::string name = "mppi-s");
  static Defaults sparse_defaults();

 protected:
  /// The trajectory every waypoint_spacing metres, then the rest of the guidance beyond its end, to
  /// the goal.
  std::vector<Vec2> make_waypoints(const PlanRequest& request, const Rollout& rollout) const override;
};

}  // namespace offroad
