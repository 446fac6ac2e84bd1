#include "control/tracking_controllers.h"

namespace offroad {

PathTrackingController::PathTrackingController(Mode mode) : mode_(mode) { PidTracker::declare(mutable_parameters()); }

void PathTrackingController::reset(const EpisodeContext& context) {
  tracker_.configure(parameters());
  tracker_.reset(context.vehicle, context.control_dt);
  const Route& route = *context.route;
  if (mode_ == Mode::reference_path) {
    tracker_.set_path(route.reference_path);
  } else {
    // extend past the goal so the look-ahead point never collapses onto the vehicle near the end
    const Vec2 start = route.start.position();
    const Vec2 d = route.goal - start;
    const double n = std::max(d.norm(), 1e-6);
    tracker_.set_path({start, route.goal, route.goal + (10.0 / n) * d});
  }
}

Action PathTrackingController::decide(const Observation& observation) { return tracker_.track(observation.state); }

PlanView PathTrackingController::plan_view() const {
  PlanView view;
  view.waypoints = tracker_.path().points();
  view.predicted_path = {tracker_.lookahead_point()};
  return view;
}

}  // namespace offroad
