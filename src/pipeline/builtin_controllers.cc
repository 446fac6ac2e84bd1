// The list of built-in controllers, in the order `offroad list` shows them: every tracking and planner
// controller is one line here; the learned controllers are one per row of the training-method table
// (learning/training_pipeline.cc), which names and describes each. A controller's code lives in its
// area (control/, planning/, learning/). A planner controller is its dense planner's kind and budget
// (planning/planner_controllers.h).
#include "control/tracking_controllers.h"
#include "learning/learned_controllers.h"
#include "offroad/registry.h"
#include "planning/cem.h"
#include "planning/mppi.h"
#include "planning/planner_controllers.h"

namespace offroad {

namespace {

ControllerFactory tracker(std::string name, std::string description, PathTrackingController::Mode mode) {
  return {std::move(name), std::move(description), [mode] { return std::make_unique<PathTrackingController>(mode); }};
}

void register_builtin_controllers(ControllerRegistry& registry) {
  using Mode = PathTrackingController::Mode;
  registry.add(tracker("pid", "PID tracker following the route's reference path", Mode::reference_path));
  registry.add(tracker("straight", "the PID tracker aimed straight at the goal (naive baseline)", Mode::straight_to_goal));

  registry.add(planner_controller("mppi-d+pid", "dense MPPI on the bicycle model over the terrain, PID tracking its waypoints",
                                  dense_planner<MppiPlanner>(), kDenseBudget));
  registry.add(planner_controller("cem-d+pid", "dense cross-entropy planner, PID tracking its waypoints",
                                  dense_planner<CemPlanner>(), kDenseBudget));
  registry.add(planner_controller("rlmppi-d+pid", "dense MPPI seeded by a rolled-out policy (RL+MPPI), PID tracking",
                                  rl_mppi_planner(), kDenseBudget));
  registry.add(planner_controller("mppi-d*+pid", "mppi-d+pid under the real-time budget (1/16)",
                                  dense_planner<MppiPlanner>(), kRealTimeBudget));
  registry.add(planner_controller("cem-d*+pid", "cem-d+pid under the real-time budget (1/16)",
                                  dense_planner<CemPlanner>(), kRealTimeBudget));
  registry.add(planner_controller("rlmppi-d*+pid", "rlmppi-d+pid under the real-time budget (1/16)",
                                  rl_mppi_planner(), kRealTimeBudget));
  registry.add(sparse_planner_controller("mppi-s+pid",
                                         "the sparse global MPPI planner alone, PID tracking its ~40 m waypoints"));

  // one learned controller per training method, named and described by its row of the method
  // table (learning/training_pipeline.cc), so a method and its controller cannot drift apart; it
  // also registers rlmppi's `prior: teacher` (planning/rollout_policy.h), as planning cannot see
  // learning's policies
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
