#include "learning/teacher_prior.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>

#include "learning/driving_observation.h"
#include "learning/policy_checkpoint.h"
#include "planning/planner.h"
#include "terrain/height_patch.h"

namespace offroad::learning {

namespace {
// The chassis origin's height above the mean ground under the wheels for the vehicle at rest
// (models/vehicle.xml: about the wheel radius, the chassis origin sitting level with the wheel centres
// after the suspension sags; VehicleInfo::cg_height is the centre of mass,
// higher). Measured with World on a slope; teacher_prior_test fails if the vehicle changes it.
constexpr double kChassisAboveGround = 0.40;
}  // namespace

TeacherRolloutPolicy::TeacherRolloutPolicy(std::shared_ptr<const DrivingPolicy> policy, const Terrain& terrain,
                                           const VehicleInfo& vehicle, Vec2 goal)
    : policy_(std::move(policy)), terrain_(&terrain), vehicle_(vehicle), goal_(goal) {
  OFFROAD_CHECK(policy_ && policy_->role == PolicyRole::teacher, "TeacherRolloutPolicy needs a teacher policy");
}

void TeacherRolloutPolicy::begin(const PlanRequest& request, const RolloutTarget& target, const PlanningModel& model) {
  if (policy_->inputs.teacher_base == TeacherBase::pid) pursuit_.begin(request, target, model);
  std::vector<Vec2> points = request.guidance;
  if (points.size() < 2) points = {Vec2{request.state.x, request.state.y}, request.goal};
  guidance_ = Polyline(std::move(points));
  progress_ = guidance_.project({request.state.x, request.state.y});
  (void)target;
}

std::vector<Vec2> TeacherRolloutPolicy::dense_points_at(Vec2 position) {
  progress_ = guidance_.project(position, progress_ - 2.0, progress_ + 20.0);
  return guidance_.resample(progress_, policy_->inputs.dense_spacing_m, policy_->inputs.dense_points);
}

Observation TeacherRolloutPolicy::observation_for(const ModelState& s) const {
  const DrivingObservationConfig& in = policy_->inputs;
  const Heightmap& hm = terrain_->heightmap;
  const Pose2 pose{s.x, s.y, s.yaw};
  const double half_l = 0.5 * vehicle_.wheelbase, half_t = 0.5 * vehicle_.track;
  auto ground = [&](double fx, double fy) {
    const Vec2 w = pose.to_world({fx, fy});
    return hm.height(w.x, w.y);
  };
  const double fl = ground(half_l, half_t), fr = ground(half_l, -half_t);
  const double rl = ground(-half_l, half_t), rr = ground(-half_l, -half_t);
  const double forward_slope = 0.5 * ((fl + fr) - (rl + rr)) / vehicle_.wheelbase;  // rise per metre ahead
  const double left_slope = 0.5 * ((fl + rl) - (fr + rr)) / vehicle_.track;         // rise per metre left
  Observation obs;
  VehicleState& v = obs.state;
  v.pose = pose;
  v.z = 0.25 * (fl + fr + rl + rr) + kChassisAboveGround;
  v.pitch = -std::atan(forward_slope);  // positive nose-down (VehicleState's convention)
  v.roll = std::atan(left_slope);       // positive left side up
  v.speed = s.speed;
  const double steer_angle = s.steer * vehicle_.max_steer_angle;
  v.yaw_rate = s.speed * std::tan(steer_angle) / vehicle_.wheelbase;
  v.steer_angle = steer_angle;
  obs.previous_action = {s.steer, s.throttle};
  obs.height_patch = sample_height_patch(*terrain_, pose, v.z, in.height_patch_size, in.height_patch_resolution_m);
  return obs;
}

Action TeacherRolloutPolicy::act(const ModelState& state) {
  const Observation obs = observation_for(state);
  const std::vector<Vec2> points = dense_points_at({state.x, state.y});
  rl::EnvObservation eo;
  if (policy_->inputs.teacher_base == TeacherBase::pid) {
    // the tracker's action on model states: the pure-pursuit prior stands in for the PID tracker,
    // which needs the real vehicle's state history (its speed integral)
    const Action base = pursuit_.act(state);
    eo.vector = teacher_features(policy_->inputs, obs, points, goal_, &base);
  } else {
    eo.vector = teacher_features(policy_->inputs, obs, points, goal_);
  }
  rl::ObservationBatch batch = rl::ObservationBatch::zeros(policy_->network->layout(), 1);
  batch.set(0, eo);
  const nn::Matrix action = policy_->network->act_deterministic(batch);
  return {std::clamp(static_cast<double>(action(0, 0)), -1.0, 1.0),
          std::clamp(static_cast<double>(action(1, 0)), -1.0, 1.0)};
}

std::shared_ptr<const DrivingPolicy> shared_teacher_policy(const std::string& checkpoint) {
  static std::mutex mutex;
  static std::map<std::string, std::shared_ptr<const DrivingPolicy>> loaded;
  std::lock_guard<std::mutex> lock(mutex);
  auto& slot = loaded[checkpoint];
  if (!slot) slot = std::make_shared<const DrivingPolicy>(load_driving_policy(checkpoint, PolicyRole::teacher));
  return slot;
}

void register_teacher_prior() {
  register_rollout_prior("teacher", [](const std::string& checkpoint, const EpisodeContext& context) {
    if (!context.terrain || !context.route)
      throw InputError("prior \"teacher\": needs the route and the terrain in the episode context");
    const std::string path = checkpoint.empty() ? default_checkpoint("teacher").string() : checkpoint;
    return std::make_shared<TeacherRolloutPolicy>(shared_teacher_policy(path), *context.terrain, context.vehicle,
                                                  context.route->goal);
  });
}

}  // namespace offroad::learning
