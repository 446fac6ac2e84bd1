// The list of built-in controllers: every controller `offroad list` shows without a plugin is one
// line here, in the order it lists them. A controller's code lives in its area (control/, planning/,
// learning/); what exists, under which name and description, is this file. A planner controller is
// its dense planner's kind and budget (planning/planner_controllers.h).
#include "control/tracking_controllers.h"
#include "learning/learned_controllers.h"
#include "learning/sac_controller.h"
#include "learning/teacher_prior.h"
#include "offroad/registry.h"
#include "planning/cem.h"
#include "planning/mppi.h"
#include "planning/planner_controllers.h"

namespace offroad {

namespace {

ControllerFactory tracker(std::string name, std::string description, PathTrackingController::Mode mode) {
  return {std::move(name), std::move(description), [mode] { return std::make_unique<PathTrackingController>(mode); }};
}

ControllerFactory learned(std::string method, std::string description, learning::PolicyRole role) {
  return {method, std::move(description),
          [method, role] { return std::make_unique<learning::LearnedController>(method, role); }};
}

ControllerFactory sac(std::string method, std::string description) {
  return {method, std::move(description), [method] { return std::make_unique<learning::SacController>(method); }};
}

void register_builtin_controllers(ControllerRegistry& registry) {
  using Mode = PathTrackingController::Mode;
  using learning::PolicyRole;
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

  registry.add(learned("teacher", "PPO teacher on MPPI-d waypoints and the exact height map (privileged)",
                       PolicyRole::teacher));
  registry.add(learned("tadpo", "TADPO student: depth camera, proprioception and MPPI-s waypoints", PolicyRole::student));
  registry.add(learned("ppo", "vanilla PPO on the student observation (depth camera, MPPI-s waypoints)",
                       PolicyRole::student));
  registry.add(learned("ppo+bc", "PPO plus a BC term toward the teacher's actions, on the student observation",
                       PolicyRole::student));
  registry.add(learned("bc", "behaviour cloning of the teacher on the student observation (teacher buffer)",
                       PolicyRole::student));
  registry.add(learned("dagger", "DAgger: the student trained on teacher labels of its own states", PolicyRole::student));
  registry.add(learned("iql", "implicit Q-learning on the teacher's data, student observation", PolicyRole::student));
  registry.add(sac("sac", "SAC on the student observation (depth camera, MPPI-s waypoints), tanh(mean) at test time"));
  registry.add(sac("sac+teacher",
                   "SAC with half of the replay buffer pre-filled by the privileged teacher (student observations)"));

  // rlmppi's `prior: teacher` (planning/rollout_policy.h): planning cannot see learning's policies
  learning::register_teacher_prior();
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
