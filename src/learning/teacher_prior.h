// The trained teacher as RL+MPPI's prior: the policy the planner rolls through its model for its
// nominal sequence and the share of samples drawn around it (Qu et al. 2024; docs/method.md, "RL+MPPI-d").
//
// The teacher was trained on World observations; inside the planner there are only model states
// (x, y, yaw, speed, steer, throttle). observation_for() builds the teacher's observation from one:
//  - pose from the state, chassis height = mean terrain height under the four wheels + the ride height;
//  - pitch and roll from the terrain under the wheelbase and track (the model's own reading of the
//    ground), lateral and vertical speed 0 (the kinematic model has none), yaw rate of the bicycle;
//  - previous action = the state's applied steer and last throttle;
//  - dense points: the plan's guidance ahead of the state, dense_spacing_m apart (at test time the
//    teacher sees MPPI-d's waypoints, which follow the same guidance; inside the planner, the plan
//    being made is the MPPI-d plan, so the guidance is the closest thing that exists);
//  - the exact height patch from sample_height_patch, as World::observe computes it;
//  - a residual teacher's base action (TeacherBase::pid): PurePursuitPolicy on the model state.
// A test compares it with World's observation of a vehicle at rest on a slope.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "learning/policy_checkpoint.h"
#include "offroad/controller.h"
#include "planning/rollout_policy.h"

namespace offroad::learning {

class TeacherRolloutPolicy : public RolloutPolicy {
 public:
  /// `policy` must be a teacher; `terrain` must outlive this object.
  TeacherRolloutPolicy(std::shared_ptr<const DrivingPolicy> policy, const Terrain& terrain, const VehicleInfo& vehicle,
                       Vec2 goal);
  void begin(const PlanRequest& request, const RolloutTarget& target, const PlanningModel& model) override;
  Action act(const ModelState& state) override;

  /// What the teacher is shown in `state` (begin() must have been called, for the guidance).
  Observation observation_for(const ModelState& state) const;
  /// The dense points ahead of `position` on the current guidance.
  std::vector<Vec2> dense_points_at(Vec2 position);

 private:
  std::shared_ptr<const DrivingPolicy> policy_;
  const Terrain* terrain_;
  VehicleInfo vehicle_;
  Vec2 goal_;
  Polyline guidance_;
  double progress_ = 0.0;
  PurePursuitPolicy pursuit_;  ///< the base action of a teacher with TeacherBase::pid
};

/// The teacher policy in `checkpoint` (loaded once per path for the process; InputError naming the
/// file if it is missing, corrupt or not a teacher).
std::shared_ptr<const DrivingPolicy> shared_teacher_policy(const std::string& checkpoint);

/// Registers the prior "teacher" (checkpoint default: baselines/teacher/seed0/policy.ckpt).
void register_teacher_prior();

}  // namespace offroad::learning
