// The PPO recipes (trainer.h):
//
//   teacher  PPO on the privileged observation (DrivingObservationKind::teacher)
//   ppo      PPO on the student observation, the same reward: the paper's "vanilla PPO" row
//   tadpo    the frozen teacher fills the teacher buffer once (student observations recorded), then
//            PPO + TAD minibatches on the student observation (docs/method.md, "The TADPO objective")
//   ppo+bc   PPO on the student observation plus a BC term on the teacher buffer
#include <algorithm>

#include "learning/training_run.h"
#include "rl/trainer.h"

namespace offroad::learning {

namespace {

// What a PPO recipe adds to plain PPO: the teacher buffer handed to the trainer, and the
// hyperparameters of that use recorded in the checkpoint's metadata.
struct TeacherTerm {
  int steps_per_env = 0;
  std::function<void(rl::PpoTrainer&, rl::TeacherData)> attach;
  const char* key = nullptr;
  nlohmann::json config;
};

// The term of a teacher-buffer config (TadpoConfig, PpoBcConfig) that `attach` hands the trainer.
template <class Config>
TeacherTerm teacher_term(const char* key, const Config& config,
                         void (rl::PpoTrainer::*attach)(rl::TeacherData, const Config&)) {
  return {config.teacher_steps_per_env,
          [config, attach](rl::PpoTrainer& trainer, rl::TeacherData data) {
            (trainer.*attach)(std::move(data), config);
          },
          key, to_json(config)};
}

TrainResult train_with_ppo(TrainingRun& run, PolicyRole role, const std::optional<TeacherTerm>& term) {
  TrainProfile& profile = run.profile();
  const bool teacher = role == PolicyRole::teacher;
  rl::PpoConfig ppo = teacher ? profile.teacher_ppo : profile.student_ppo;
  ppo.seed = run.seed();

  std::optional<rl::TeacherData> teacher_data;
  if (term) teacher_data = run.fill_teacher_buffer(term->steps_per_env, ppo.gamma, ppo.gae_lambda);

  auto envs = run.envs(teacher ? DrivingObservationKind::teacher : DrivingObservationKind::student,
                       /*privileged_teacher=*/false);
  rl::ActorCritic policy(envs->layout(), 2, teacher ? profile.teacher_network : profile.student_network,
                         run.seed_for("network"));
  rl::PpoTrainer trainer(*envs, policy, ppo);
  if (term) term->attach(trainer, std::move(*teacher_data));

  const auto save = [&] {
    nlohmann::json extra = {{"ppo", to_json(ppo)}};
    if (term) extra[term->key] = term->config;
    run.save_policy(policy, role, trainer.env_steps(), std::move(extra));
  };
  const long long total_steps =
      trainer.total_iterations() * trainer.config().steps_per_env * trainer.rollout().envs();
  const TrainingRun::Resumable resumable{[&](rl::TrainingState& state) { trainer.save_state(state); },
                                         [&](const rl::TrainingState& state) { trainer.restore_state(state); }};
  TrainResult result;
  result.last = run.loop(trainer.total_iterations(), total_steps, [&] { return trainer.iterate(); }, save, &resumable);
  result.env_steps = trainer.env_steps();
  return run.finish(result);
}

}  // namespace

TrainResult train_teacher(TrainingRun& run) {
  TrainProfile& profile = run.profile();
  if (profile.env.inputs.teacher_base == TeacherBase::pid) {
    profile.teacher_network.base_action_offset = teacher_base_offset(profile.env.inputs);
    // the base already drives: exploration noise of std 0.6 (log-std -0.5) on top of it mostly
    // weaves the vehicle off its path, so a residual teacher starts at std 0.37
    profile.teacher_network.initial_log_std = std::min(profile.teacher_network.initial_log_std, -1.0);
  }
  return train_with_ppo(run, PolicyRole::teacher, std::nullopt);
}

TrainResult train_ppo(TrainingRun& run) { return train_with_ppo(run, PolicyRole::student, std::nullopt); }

TrainResult train_tadpo(TrainingRun& run) {
  return train_with_ppo(run, PolicyRole::student,
                        teacher_term("tadpo", run.profile().tadpo, &rl::PpoTrainer::set_teacher_data));
}

TrainResult train_ppo_bc(TrainingRun& run) {
  return train_with_ppo(run, PolicyRole::student,
                        teacher_term("ppo_bc", run.profile().ppo_bc, &rl::PpoTrainer::set_bc_data));
}

}  // namespace offroad::learning
