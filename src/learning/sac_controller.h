// The `sac` and `sac+teacher` controllers: MPPI-s waypoints + depth camera + proprioception (the
// student observation, DrivingObserver configured from the checkpoint) -> the SAC actor, acting
// deterministically with tanh(mean).
//
// Parameter `checkpoint` (default baselines/<method>/seed0/policy.ckpt under the data folder).
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "learning/driving_observation.h"
#include "learning/sac_checkpoint.h"
#include "offroad/controller.h"
#include "offroad/registry.h"

namespace offroad::learning {

class SacController : public Controller {
 public:
  /// `method` ("sac" or "sac+teacher") names the controller and its default checkpoint.
  explicit SacController(std::string method);
  std::string name() const override { return method_; }
  ObservationSpec observation_spec() const override;
  /// Loads the checkpoint (once per path; InputError naming the file if missing or incompatible).
  void reset(const EpisodeContext& context) override;
  PlanView plan_view() const override;

  /// The loaded policy (null before the first reset).
  const SacPolicy* policy() const { return policy_ ? &*policy_ : nullptr; }

 protected:
  Action decide(const Observation& observation) override;

 private:
  std::string method_;
  std::optional<SacPolicy> policy_;
  std::string loaded_path_;
  std::unique_ptr<DrivingObserver> observer_;
};

/// Adds `sac` and `sac+teacher` to `registry`.
void register_sac_controllers(ControllerRegistry& registry);

}  // namespace offroad::learning
