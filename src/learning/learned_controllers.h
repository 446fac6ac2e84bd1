// The learned controllers of the comparison table, one per training method (training_pipeline.h),
// each driving from a checkpoint in baselines/:
//
//   teacher   MPPI-d waypoints + exact height patch + proprioception -> the PPO teacher policy
//   tadpo     MPPI-s waypoints + depth camera + proprioception      -> the TADPO student
//   ppo, ppo+bc, bc, dagger, iql, sac, sac+teacher, gps   the same student observation -> those
//             methods' students
//
// The observation is DrivingObserver's, configured from the checkpoint - the code DrivingEnv trains
// with - and the action is the policy's deterministic one (rl::Policy::act_deterministic: the
// clipped mean of a Gaussian policy, tanh(mean) of SAC's squashed one).
//
// Parameters: `checkpoint` (default baselines/<method>/seed0/policy.ckpt under the data folder;
// a relative path given by the user is relative to the working directory). The teacher also has
// `dense_guidance` ("mppi", the default, or "reference": the route's path, as in training) and
// `dense_budget` (MPPI-d model steps per plan).
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "control/stuck_recovery.h"
#include "learning/driving_observation.h"
#include "learning/policy_checkpoint.h"
#include "offroad/controller.h"
#include "offroad/registry.h"

namespace offroad::learning {

class LearnedController : public Controller {
 public:
  /// `method` names the controller and its default checkpoint.
  LearnedController(std::string method, PolicyRole role);
  std::string name() const override { return method_; }
  ObservationSpec observation_spec() const override;
  /// Loads the checkpoint (once per path; InputError naming the file if missing or incompatible).
  void reset(const EpisodeContext& context) override;
  PlanView plan_view() const override;

  /// The loaded policy (null before the first reset).
  const DrivingPolicy* policy() const { return policy_ ? &*policy_ : nullptr; }

 protected:
  Action decide(const Observation& observation) override;

 private:
  std::string method_;
  PolicyRole role_;
  std::optional<DrivingPolicy> policy_;
  std::string loaded_path_;
  std::unique_ptr<DrivingObserver> observer_;
  StuckRecovery recovery_;  ///< the teacher's (it plans with MPPI-d as the planner controllers do)
};

/// Adds one LearnedController per training method to `registry`, and the teacher as RL+MPPI's prior.
void register_learning_controllers(ControllerRegistry& registry);

}  // namespace offroad::learning
