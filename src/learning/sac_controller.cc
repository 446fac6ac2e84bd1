#include "learning/sac_controller.h"

#include "learning/policy_checkpoint.h"
#include "offroad/error.h"

namespace offroad::learning {

SacController::SacController(std::string method) : method_(std::move(method)) {
  mutable_parameters().string("checkpoint", "", {},
                     "policy checkpoint file (empty: baselines/" + method_ + "/seed0/policy.ckpt in the data folder)");
}

ObservationSpec SacController::observation_spec() const {
  if (!observer_) throw std::logic_error("internal error: " + method_ + ": observation_spec() before reset()");
  return observer_->spec();
}

void SacController::reset(const EpisodeContext& context) {
  const std::string given = parameters().get_string("checkpoint");
  const std::filesystem::path path = given.empty() ? default_checkpoint(method_) : std::filesystem::path(given);
  if (!policy_ || loaded_path_ != path.string()) {
    policy_ = load_sac_policy(path);
    loaded_path_ = path.string();
  }
  observer_ = std::make_unique<DrivingObserver>(policy_->inputs, /*teacher=*/false, /*student=*/true);
  observer_->reset(context);
}

Action SacController::decide(const Observation& observation) {
  OFFROAD_CHECK(observer_ && policy_, "act() before reset()");
  DrivingObserver::Assembled assembled = observer_->assemble(observation);
  EnvObservation obs;
  obs.vector = std::move(assembled.student);
  obs.image = std::move(assembled.image);
  ObservationBatch batch = ObservationBatch::zeros(policy_->actor->layout(), 1);
  batch.set(0, obs);
  const nn::Matrix action = policy_->actor->act_deterministic(batch);
  return {static_cast<double>(action(0, 0)), static_cast<double>(action(1, 0))};
}

PlanView SacController::plan_view() const {
  PlanView view;
  if (observer_) view.waypoints = observer_->sparse_waypoints();
  return view;
}

void register_sac_controllers(ControllerRegistry& registry) {
  registry.add({"sac", "SAC on the student observation (depth camera, MPPI-s waypoints), tanh(mean) at test time",
                [] { return std::make_unique<SacController>("sac"); }});
  registry.add({"sac+teacher",
                "SAC with half of the replay buffer pre-filled by the privileged teacher (student observations)",
                [] { return std::make_unique<SacController>("sac+teacher"); }});
}

}  // namespace offroad::learning
