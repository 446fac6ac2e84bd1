#include "learning/learned_controllers.h"

#include "learning/tdmpc_controllers.h"
#include "learning/teacher_prior.h"
#include "learning/training_pipeline.h"
#include "offroad/error.h"
#include "planning/planner_controllers.h"

namespace offroad::learning {

LearnedController::LearnedController(std::string method, PolicyRole role) : method_(std::move(method)), role_(role) {
  mutable_parameters().string(
      "checkpoint", "", {},
      "policy checkpoint file (empty: baselines/" + method_ + "/seed0/policy.ckpt in the data folder)");
  if (role_ == PolicyRole::teacher) {
    mutable_parameters()
        .string("dense_guidance", "mppi", {"mppi", "reference"},
                "the teacher's dense waypoints: MPPI-d's (the paper's) or the route's reference path (as trained)")
        // MPPI-d at test time plans with the dense planners' default budget
        .integer("dense_budget", kDenseBudget, 1000, 1LL << 32, "MPPI-d model steps per plan");
    // the planner controllers' stuck recovery (control/stuck_recovery.h): the policy never learnt to
    // reverse out of a ditch wall or off an obstacle, and MPPI-d beside it never reverses
    StuckRecovery::declare(mutable_parameters());
  }
}

ObservationSpec LearnedController::observation_spec() const {
  if (!observer_) throw std::logic_error("internal error: " + method_ + ": observation_spec() before reset()");
  return observer_->spec();
}

void LearnedController::reset(const EpisodeContext& context) {
  const std::string given = parameters().get_string("checkpoint");
  const std::filesystem::path path = given.empty() ? default_checkpoint(method_) : std::filesystem::path(given);
  if (!policy_ || loaded_path_ != path.string()) {
    policy_ = load_driving_policy(path, role_);
    loaded_path_ = path.string();
  }
  DrivingObservationConfig inputs = policy_->inputs;
  if (role_ == PolicyRole::teacher) {
    inputs.dense_source = parameters().get_string("dense_guidance") == "mppi" ? DenseSource::mppi : DenseSource::reference;
    inputs.dense_budget = parameters().get_integer("dense_budget");
  } else if (inputs.student_guidance == StudentGuidance::dense) {
    // the dense-guidance ablation plans MPPI-d at test time as the teacher does (its default budget)
    inputs.dense_budget = kDenseBudget;
  }
  observer_ = std::make_unique<DrivingObserver>(inputs, role_ == PolicyRole::teacher, role_ == PolicyRole::student);
  observer_->reset(context);
  if (role_ == PolicyRole::teacher) {
    recovery_.configure(parameters());
    recovery_.reset();
  }
}

Action LearnedController::decide(const Observation& observation) {
  OFFROAD_CHECK(observer_ && policy_, "act() before reset()");
  if (role_ == PolicyRole::teacher) {
    if (const std::optional<Action> reverse = recovery_.step(observation.state)) return *reverse;
    // backed out: the plan describes the pose the vehicle left
    if (recovery_.ended()) observer_->restart_dense_plan();
  }
  DrivingObserver::Assembled assembled = observer_->assemble(observation);
  rl::EnvObservation obs;
  if (role_ == PolicyRole::teacher) {
    obs.vector = std::move(assembled.teacher);
  } else {
    obs.vector = std::move(assembled.student);
    obs.image = std::move(assembled.image);
  }
  rl::ObservationBatch batch = rl::ObservationBatch::zeros(policy_->network->layout(), 1);
  batch.set(0, obs);
  const nn::Matrix action = policy_->network->act_deterministic(batch);
  return {static_cast<double>(action(0, 0)), static_cast<double>(action(1, 0))};
}

PlanView LearnedController::plan_view() const {
  PlanView view;
  if (observer_) view.waypoints = role_ == PolicyRole::teacher ? observer_->dense_guidance() : observer_->sparse_waypoints();
  return view;
}

void register_learning_controllers(ControllerRegistry& registry) {
  for (const TrainingMethod& method : training_method_table()) {
    if (method.name == kTdmpcMethod) continue;  // it plans: its own controllers, below
    const std::string name = method.name;
    const PolicyRole role = method.role;
    registry.add({name, method.controller_description,
                  [name, role] { return std::make_unique<LearnedController>(name, role); }});
  }
  register_tdmpc_controllers(registry);
  register_teacher_prior();  // RL+MPPI's `prior: teacher`
}

}  // namespace offroad::learning
