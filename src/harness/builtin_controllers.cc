// The explicit list of built-in controllers: what exists is this one file.
#include "control/tracking_controllers.h"
#include "learning/learned_controllers.h"
#include "offroad/registry.h"
#include "planning/planner_controllers.h"

namespace offroad {

namespace {
void register_builtin_controllers(ControllerRegistry& registry) {
  registry.add({"pid", "PID tracker following the route's reference path",
                [] { return std::make_unique<PathTrackingController>(PathTrackingController::Mode::reference_path); }});
  registry.add({"straight", "the PID tracker aimed straight at the goal (naive baseline)",
                [] { return std::make_unique<PathTrackingController>(PathTrackingController::Mode::straight_to_goal); }});
  register_planning_controllers(registry);
  learning::register_learning_controllers(registry);
}
}  // namespace

ControllerRegistry& default_registry() {
  static ControllerRegistry registry = [] {
    ControllerRegistry r;
    register_builtin_controllers(r);
    return r;
  }();
  return registry;
}

}  // namespace offroad
