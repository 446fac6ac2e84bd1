#include "planning/sparse_planner.h"

#include <memory>

namespace offroad {

Planner::Defaults SparsePlanner::sparse_defaults() {
  Defaults d;
  d.dt = 0.5;
  d.horizon = 120;
  d.budget = 120LL * 2048;
  d.steer_sigma = 0.3;
  d.throttle_sigma = 0.3;
  d.waypoint_spacing = 40.0;
  d.cost_to_go = true;
  return d;
}

SparsePlanner::SparsePlanner(std::string name) : MppiPlanner(std::move(name), sparse_defaults()) {
  set_policy(std::make_shared<PurePursuitPolicy>());
}

std::vector<Vec2> SparsePlanner::make_waypoints(const PlanRequest& request, const Rollout& rollout) const {
  std::vector<Vec2> points;
  for (const ModelState& m : rollout.states) points.push_back({m.x, m.y});
  // a horizon longer than the drive loiters around the goal after reaching it: cut at the first pass
  // within a quarter spacing
  size_t closest = 0;
  for (size_t i = 1; i < points.size(); ++i) {
    if ((points[i] - request.goal).norm() < (points[closest] - request.goal).norm()) closest = i;
    if ((points[i] - request.goal).norm() < 0.25 * waypoint_spacing()) break;
  }
  if ((points[closest] - request.goal).norm() < 0.5 * waypoint_spacing()) {
    points.resize(closest + 1);
    points.push_back(request.goal);
  }
  const Vec2 end = points.back();
  if ((end - request.goal).norm() > 0.5 * waypoint_spacing()) {
    // the horizon ended short of the goal: continue along the guidance from the end's projection
    const Polyline guidance(request.guidance.empty() ? std::vector<Vec2>{points.front(), request.goal}
                                                     : request.guidance);
    const double s_end = guidance.project(end);
    for (double s = s_end + waypoint_spacing(); s < guidance.length(); s += waypoint_spacing())
      points.push_back(guidance.point_at(s));
    points.push_back(request.goal);
  }
  return resample_by_arc_length(points, waypoint_spacing());
}

}  // namespace offroad
