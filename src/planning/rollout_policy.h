// Policies rolled through the planning model: the prior of RL+MPPI (Qu et al. 2024) and of MPPI-s.
//
// RL+MPPI takes its nominal sequence and a share of its samples from rolling a policy through the
// model. The default policy is a pure-pursuit tracker of the guidance with a proportional speed loop;
// the learning code plugs a trained teacher in by deriving from RolloutPolicy.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "offroad/controller.h"
#include "offroad/geometry.h"
#include "offroad/observation.h"
#include "planning/planning_model.h"

namespace offroad {

struct PlanRequest;

/// A closed-loop policy over model states.
class RolloutPolicy {
 public:
  virtual ~RolloutPolicy() = default;
  /// Called once per plan, before act(): what the plan aims at and the model the rollout runs in.
  virtual void begin(const PlanRequest& request, const RolloutTarget& target, const PlanningModel& model) {}
  /// The command for one model state; values outside [-1, 1] are clamped.
  virtual Action act(const ModelState& state) = 0;
};

/// Pure pursuit of the guidance (or the straight line to the target if there is none), throttle from
/// the speed error, the speed lowered where the path curves.
class PurePursuitPolicy : public RolloutPolicy {
 public:
  struct Gains {
    double lookahead_min = 5.0;       ///< metres
    double lookahead_time = 0.8;      ///< seconds of speed added to the look-ahead
    double speed_gain = 0.5;          ///< throttle per m/s of speed error
    double lateral_accel_limit = 2.5; ///< m/s^2: the speed is capped by sqrt(limit / curvature)
  };
  PurePursuitPolicy() = default;
  explicit PurePursuitPolicy(const Gains& gains) : gains_(gains) {}
  void begin(const PlanRequest& request, const RolloutTarget& target, const PlanningModel& model) override;
  Action act(const ModelState& state) override;

 private:
  Gains gains_;
  Polyline path_;
  double progress_ = 0, target_speed_ = 0, wheelbase_ = 1, max_steer_ = 1;
};

/// The priors RL+MPPI can be given by name (the controllers' `prior` parameter). "pursuit" (the
/// PurePursuitPolicy) is built in; the learning area adds "teacher" (the trained privileged policy),
/// so planning does not depend on learning. A factory gets the checkpoint named by the controller's
/// `prior_checkpoint` parameter (empty: the prior's default) and the episode's context; it throws
/// InputError for a checkpoint it cannot use.
using RolloutPriorFactory =
    std::function<std::shared_ptr<RolloutPolicy>(const std::string& checkpoint, const EpisodeContext& context)>;
/// Adds or replaces a prior (thread-safe).
void register_rollout_prior(const std::string& name, RolloutPriorFactory factory);
/// A new prior; InputError naming `name` and the known priors if there is no such prior.
std::shared_ptr<RolloutPolicy> make_rollout_prior(const std::string& name, const std::string& checkpoint,
                                                  const EpisodeContext& context);
std::vector<std::string> rollout_prior_names();

/// Rolls `policy` through `model` for `horizon` steps from `start` and returns its commands.
std::vector<Action> roll_out_policy(RolloutPolicy& policy, const PlanningModel& model, const ModelState& start,
                                    const RolloutTarget& target, int horizon);

}  // namespace offroad
