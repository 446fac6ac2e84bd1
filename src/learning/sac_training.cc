#include "learning/sac_training.h"

#include <chrono>
#include <cstdio>

#include "core/paths.h"
#include "core/random.h"
#include "learning/policy_checkpoint.h"
#include "learning/sac_checkpoint.h"
#include "rl/sac.h"
#include "rl/teacher_buffer.h"
#include "offroad/error.h"

namespace offroad::learning {

namespace {

using Clock = std::chrono::steady_clock;

void say(std::ostream* progress, const std::string& line) {
  if (progress) *progress << line << std::endl;
}

}  // namespace

TrainResult run_sac_training(const TrainOptions& options, TrainProfile profile, std::ostream* progress) {
  apply_student_base(options, profile);  // SAC has no residual form: refuses --student-base
  const std::string& method = options.method;
  if (method != "sac" && method != "sac+teacher")
    throw InputError("train: run_sac_training got method \"" + method + "\" (known: sac, sac+teacher)");
  const bool with_teacher = method == "sac+teacher";
  const auto start = Clock::now();
  const std::filesystem::path out = options.out.empty() ? default_run_dir(method, options.seed) : options.out;
  prepare_run_folder(options, out);
  SacConfig sac = profile.sac;
  sac.seed = derive_seed(options.seed, {hash_name("train"), hash_name(method.c_str())});
  validate(sac);

  // sac+teacher: the teacher and the observation config it was trained with, checked before any work
  std::optional<DrivingPolicy> teacher;
  std::filesystem::path teacher_file;
  if (with_teacher) {
    teacher_file = options.teacher.empty() ? default_checkpoint("teacher") : options.teacher;
    teacher = load_driving_policy(teacher_file, PolicyRole::teacher);
    profile.env.inputs = teacher->inputs;
    say(progress, "teacher: " + teacher_file.string() + " (" + std::to_string(teacher->metadata.steps) + " steps)");
  }

  const auto routes = std::make_shared<const std::vector<DrivingRoute>>(profile_routes(profile.routes));
  say(progress, method + " [" + profile.name + ", seed " + std::to_string(options.seed) + "]: " +
                    std::to_string(routes->size()) + " routes, " + std::to_string(profile.num_envs) + " envs on " +
                    std::to_string(profile.threads) + " threads -> " + out.string());
  ThreadPool pool(profile.threads);
  TrainResult result;

  std::optional<TeacherData> teacher_data;
  if (teacher) {
    DrivingEnvConfig buffer_env = profile.env;
    buffer_env.observation = DrivingObservationKind::student;
    buffer_env.privileged_teacher = true;
    auto envs = make_driving_envs(routes, buffer_env, profile.num_envs, &pool);
    ActorCriticTeacher frozen(*teacher->network, /*privileged=*/true);
    // teacher_fraction of the capacity, rounded down to whole VecEnv steps
    const int steps_per_env =
        static_cast<int>(sac.teacher_fraction * double(sac.replay_capacity) / profile.num_envs);
    if (steps_per_env < 1) throw InputError("train: sac+teacher: the replay buffer is too small for one teacher step");
    teacher_data = fill_teacher_buffer_reporting(*envs, frozen, steps_per_env, sac.gamma, 0.95,
                                                 derive_seed(sac.seed, {hash_name("teacher-buffer")}), progress);
    result.teacher_buffer_steps = teacher_data->buffer.size();
  }

  DrivingEnvConfig env_config = profile.env;
  env_config.observation = DrivingObservationKind::student;
  env_config.privileged_teacher = false;
  auto envs = make_driving_envs(routes, env_config, profile.num_envs, &pool);
  SacAgent agent(envs->layout(), envs->action_size(), profile.sac_network, sac.initial_alpha,
                 derive_seed(sac.seed, {hash_name("network")}));
  SacTrainer trainer(*envs, agent, sac);
  if (teacher_data) {
    trainer.set_teacher_data(*teacher_data);
    teacher_data.reset();  // the replay buffer holds its compact copy
  }
  say(progress, "replay buffer: " + std::to_string(sac.replay_capacity) + " transitions x " +
                    std::to_string(ReplayBuffer::bytes_per_transition(envs->layout(), envs->action_size())) +
                    " bytes, " + std::to_string(trainer.replay().frozen()) + " frozen teacher transitions");

  nlohmann::json run = {{"method", method}, {"seed", options.seed}, {"profile", to_json(profile)},
                        {"sac", to_json(sac)}};
  if (teacher) run["teacher_checkpoint"] = teacher_file.string();
  const auto save = [&](long long steps) {
    nn::TrainingMetadata metadata;
    metadata.method = method;
    metadata.seed = options.seed;
    metadata.steps = steps;
    metadata.extra = {{"profile", profile.name}, {"sac", to_json(sac)}};
    save_sac_policy(out / "policy.ckpt", agent, profile.env.inputs, metadata);
  };

  TrainingLog log(out / "training.csv");
  const std::string title = method + " (seed " + std::to_string(options.seed) + ")";
  const long long total_steps =
      trainer.total_iterations() * static_cast<long long>(sac.steps_per_env) * profile.num_envs;
  while (trainer.iteration() < trainer.total_iterations()) {
    result.last = trainer.iterate();
    log.append(result.last);
    say(progress, progress_line(result.last, trainer.total_iterations(), total_steps));
    if (trainer.iteration() % profile.checkpoint_every == 0 || trainer.iteration() == trainer.total_iterations()) {
      save(trainer.env_steps());
      write_learning_curve(log.history(), title, out / "learning_curve.png");
    }
  }
  result.env_steps = trainer.env_steps();
  result.checkpoint = out / "policy.ckpt";
  result.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  run["env_steps"] = result.env_steps;
  run["updates"] = trainer.updates();
  run["teacher_buffer_steps"] = result.teacher_buffer_steps;
  run["replay_bytes_per_transition"] = ReplayBuffer::bytes_per_transition(envs->layout(), envs->action_size());
  run["wall_time_s"] = result.seconds;
  run["final_return"] = result.last.episodic_return;
  run["final_success_rate"] = result.last.success_rate;
  run["final_alpha"] = agent.alpha();
  write_file_atomic(out / "run.json", run.dump(2) + "\n");
  say(progress, "wrote " + result.checkpoint.string() + ", training.csv, learning_curve.png, run.json");
  return result;
}

}  // namespace offroad::learning
