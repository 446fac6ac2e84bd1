#include "planning/rollout_policy.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>

#include "offroad/error.h"

#include "planning/planner.h"

namespace offroad {

void PurePursuitPolicy::begin(const PlanRequest& request, const RolloutTarget& target, const PlanningModel& model) {
  std::vector<Vec2> points = request.guidance;
  if (points.size() < 2) points = {target.line_origin, target.target};
  path_ = Polyline(std::move(points));
  progress_ = path_.project({request.state.x, request.state.y});
  target_speed_ = target.target_speed;
  wheelbase_ = model.config().vehicle.wheelbase;
  max_steer_ = model.config().vehicle.max_steer_angle;
}

Action PurePursuitPolicy::act(const ModelState& s) {
  const Vec2 p{s.x, s.y};
  progress_ = path_.project(p, progress_ - 2.0, progress_ + 30.0);
  const double lookahead = gains_.lookahead_min + gains_.lookahead_time * std::max(s.speed, 0.0);
  const Pose2 pose{s.x, s.y, s.yaw};
  const Vec2 local = pose.to_local(path_.point_at(progress_ + lookahead));
  const double d2 = std::max(local.x * local.x + local.y * local.y, 1e-6);
  const double curvature = 2.0 * local.y / d2;
  const double steer = std::atan(curvature * wheelbase_) / max_steer_;
  const double speed_cap = std::sqrt(gains_.lateral_accel_limit / std::max(std::abs(curvature), 1e-6));
  const double speed = std::min(target_speed_, speed_cap);
  return {std::clamp(steer, -1.0, 1.0), std::clamp(gains_.speed_gain * (speed - s.speed), -1.0, 1.0)};
}

namespace {
struct PriorRegistry {
  std::mutex mutex;
  std::map<std::string, RolloutPriorFactory> factories{
      {"pursuit", [](const std::string&, const EpisodeContext&) { return std::make_shared<PurePursuitPolicy>(); }}};
};
PriorRegistry& priors() {
  static PriorRegistry registry;
  return registry;
}
}  // namespace

void register_rollout_prior(const std::string& name, RolloutPriorFactory factory) {
  PriorRegistry& r = priors();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.factories[name] = std::move(factory);
}

std::vector<std::string> rollout_prior_names() {
  PriorRegistry& r = priors();
  std::lock_guard<std::mutex> lock(r.mutex);
  std::vector<std::string> names;
  for (const auto& [name, factory] : r.factories) names.push_back(name);
  return names;
}

std::shared_ptr<RolloutPolicy> make_rollout_prior(const std::string& name, const std::string& checkpoint,
                                                  const EpisodeContext& context) {
  RolloutPriorFactory factory;
  {
    PriorRegistry& r = priors();
    std::lock_guard<std::mutex> lock(r.mutex);
    const auto it = r.factories.find(name);
    if (it == r.factories.end()) {
      std::string known;
      for (const auto& [n, f] : r.factories) known += (known.empty() ? "" : ", ") + n;
      throw InputError("parameter \"prior\": unknown rollout prior \"" + name + "\" (known: " + known + ")");
    }
    factory = it->second;
  }
  return factory(checkpoint, context);
}

std::vector<Action> roll_out_policy(RolloutPolicy& policy, const PlanningModel& model, const ModelState& start,
                                    const RolloutTarget& target, int horizon) {
  RolloutBatch batch;
  batch.start(model, start, target, 1);
  std::vector<Action> out(horizon);
  ModelState s = start;
  for (int t = 0; t < horizon; ++t) {
    const Action a = policy.act(s);
    // a learned policy may emit non-finite values; they become "coast straight" rather than NaN costs
    const float steer = std::isfinite(a.steer) ? static_cast<float>(std::clamp(a.steer, -1.0, 1.0)) : 0.0f;
    const float throttle = std::isfinite(a.throttle) ? static_cast<float>(std::clamp(a.throttle, -1.0, 1.0)) : 0.0f;
    out[t] = {steer, throttle};
    batch.step(&steer, &throttle);
    s = batch.state(0);
  }
  return out;
}

}  // namespace offroad
