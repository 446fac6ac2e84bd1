// MPPI (Williams et al.): Gaussian perturbations of the nominal control sequence, importance weights
// softmax(-(S - min S) / lambda) over all samples, the weighted average of the perturbations added to
// the nominal, warm-started from the previous solution shifted by the elapsed steps.
//
// With a RolloutPolicy attached it is RL+MPPI (Qu et al., IEEE T-IV 2024): the policy is rolled
// through the model, and a share of the samples perturb the policy's sequence instead of the warm
// start, so the weighted average blends both.
#pragma once

#include <memory>
#include <string>

#include "planning/planner.h"
#include "planning/rollout_policy.h"

namespace offroad {

class MppiPlanner : public Planner {
 public:
  /// `defaults` set the shared parameters' defaults (dense: 0.1 s x 45 steps; sparse differs).
  explicit MppiPlanner(std::string name = "mppi", const Defaults& defaults = Defaults{});
  /// Makes this RL+MPPI: `policy` supplies a nominal and the share "policy_share" of the samples.
  void set_policy(std::shared_ptr<RolloutPolicy> policy) { policy_ = std::move(policy); }
  bool has_policy() const { return policy_ != nullptr; }

 protected:
  void configure_algorithm(const Parameters& params) override;
  void optimise(const PlanRequest& request, const ModelState& start, const RolloutTarget& target) override;

 private:
  double temperature_ = 1, policy_share_ = 0;
  int smoothing_window_ = 1;
  std::shared_ptr<RolloutPolicy> policy_;
  std::vector<float> policy_steer_, policy_throttle_, delta_steer_, delta_throttle_;
  std::vector<double> weights_;
};

/// Moving average over `window` steps (odd; 1 leaves it unchanged), the window shrinking at the ends.
void moving_average(std::vector<float>& values, int window);

}  // namespace offroad
