#include "learning/training_pipeline.h"

#include <chrono>

#include "core/paths.h"
#include "core/random.h"
#include "learning/learned_controllers.h"
#include "learning/policy_checkpoint.h"
#include "learning/tadpo.h"
#include "offroad/error.h"
#include "scenario/suite.h"

namespace offroad::learning {

namespace {

using Clock = std::chrono::steady_clock;

TrainProfile quick_profile() {
  TrainProfile p;
  p.name = "quick";
  p.routes.train_suite = false;
  p.routes.random_count = 4;
  p.routes.random_terrains = 1;
  p.routes.random_preset = "flat";
  p.routes.random_options.min_length_m = 30.0;
  p.routes.random_options.max_length_m = 60.0;
  p.routes.random_options.time_base_s = 10.0;
  p.num_envs = 4;
  p.teacher_ppo.steps_per_env = 64;
  p.teacher_ppo.total_steps = 4LL * 64 * 3;
  p.teacher_ppo.minibatch_size = 128;
  p.teacher_ppo.epochs = 4;
  p.student_ppo.steps_per_env = 32;
  p.student_ppo.total_steps = 4LL * 32 * 2;
  p.student_ppo.minibatch_size = 64;
  p.student_ppo.epochs = 2;
  p.tadpo.teacher_steps_per_env = 32;
  p.checkpoint_every = 1;
  return p;
}

// Sized so each run fits the 45-minute budget on two cores at the measured throughput
// (docs/learning.md: teacher ~450 env steps/s, student ~160 with rendering, updates included).
TrainProfile full_profile() {
  TrainProfile p;
  p.name = "full";
  p.routes.train_suite = true;
  p.routes.random_count = 50;
  p.routes.random_terrains = 10;
  p.routes.random_preset = "hybrid";
  p.num_envs = 8;
  p.teacher_ppo.steps_per_env = 256;
  p.teacher_ppo.total_steps = 1'000'000;
  p.teacher_network.actor_hidden = {128, 128};
  p.teacher_network.critic_hidden = {128, 128};
  p.teacher_network.initial_log_std = -0.5;
  p.student_ppo.steps_per_env = 256;
  p.student_ppo.total_steps = 350'000;
  p.student_network.actor_hidden = {128, 128};
  p.student_network.critic_hidden = {128, 128};
  p.student_network.initial_log_std = -0.5;
  p.tadpo.teacher_steps_per_env = 2048;
  p.checkpoint_every = 10;
  return p;
}

std::vector<DrivingRoute> training_routes(const TrainingRoutes& r) {
  std::vector<DrivingRoute> routes;
  if (r.train_suite) routes = routes_from_suite(load_suite("train"));
  if (r.random_count > 0) {
    std::vector<DrivingRoute> random =
        random_routes(r.random_preset, r.random_count, r.random_terrains, r.random_options, r.random_seed);
    routes.insert(routes.end(), random.begin(), random.end());
  }
  if (routes.empty()) throw InputError("train: the profile has no training routes");
  return routes;
}

nlohmann::json routes_json(const TrainingRoutes& r) {
  return {{"train_suite", r.train_suite},       {"random_count", r.random_count},
          {"random_terrains", r.random_terrains}, {"random_preset", r.random_preset},
          {"random_min_length_m", r.random_options.min_length_m},
          {"random_max_length_m", r.random_options.max_length_m}, {"random_seed", r.random_seed}};
}

void say(std::ostream* progress, const std::string& line) {
  if (progress) *progress << line << std::endl;
}

// Trains `policy` on `envs` to the trainer's total, logging and checkpointing as it goes.
IterationStats train_loop(PpoTrainer& trainer, const TrainProfile& profile,
                          const std::string& title, const std::filesystem::path& out,
                          const std::function<void(long long steps)>& save, std::ostream* progress) {
  TrainingLog log(out / "training.csv");
  IterationStats last;
  const long long total_steps =
      trainer.total_iterations() * trainer.config().steps_per_env * trainer.rollout().envs();
  while (trainer.iteration() < trainer.total_iterations()) {
    last = trainer.iterate();
    log.append(last);
    say(progress, progress_line(last, trainer.total_iterations(), total_steps));
    if (trainer.iteration() % profile.checkpoint_every == 0 || trainer.iteration() == trainer.total_iterations()) {
      save(trainer.env_steps());
      write_learning_curve(log.history(), title, out / "learning_curve.png");
    }
  }
  return last;
}

}  // namespace

TrainProfile train_profile(const std::string& name) {
  if (name == "quick") return quick_profile();
  if (name == "full") return full_profile();
  throw InputError("train: unknown profile \"" + name + "\" (known: quick, full)");
}

nlohmann::json to_json(const TrainProfile& p) {
  return {{"name", p.name},
          {"routes", routes_json(p.routes)},
          {"num_envs", p.num_envs},
          {"threads", p.threads},
          {"observation", to_json(p.env.inputs)},
          {"teacher_ppo", to_json(p.teacher_ppo)},
          {"teacher_network", to_json(p.teacher_network)},
          {"student_ppo", to_json(p.student_ppo)},
          {"student_network", to_json(p.student_network)},
          {"tadpo", to_json(p.tadpo)},
          {"checkpoint_every", p.checkpoint_every}};
}

TrainResult run_training(const TrainOptions& options, std::ostream* progress) {
  const std::string& method = options.method;
  if (method != "teacher" && method != "tadpo" && method != "ppo")
    throw InputError("train: unknown method \"" + method + "\" (known: teacher, tadpo, ppo)");
  TrainProfile profile = train_profile(options.profile);
  const auto start = Clock::now();
  const std::filesystem::path out = options.out.empty() ? default_run_dir(method, options.seed) : options.out;
  std::filesystem::create_directories(out);

  // tadpo: the teacher and the observation config it was trained with, checked before any work
  std::optional<DrivingPolicy> teacher;
  std::filesystem::path teacher_file;
  if (method == "tadpo") {
    const std::filesystem::path& file = teacher_file =
        options.teacher.empty() ? default_run_dir("teacher", options.seed) / "policy.ckpt" : options.teacher;
    teacher = load_driving_policy(file, PolicyRole::teacher);
    profile.env.inputs = teacher->inputs;
    say(progress, "teacher: " + file.string() + " (" + std::to_string(teacher->metadata.steps) + " steps)");
  }

  const auto routes = std::make_shared<const std::vector<DrivingRoute>>(training_routes(profile.routes));
  say(progress, method + " [" + profile.name + ", seed " + std::to_string(options.seed) + "]: " +
                    std::to_string(routes->size()) + " routes, " + std::to_string(profile.num_envs) + " envs on " +
                    std::to_string(profile.threads) + " threads -> " + out.string());
  ThreadPool pool(profile.threads);
  const PolicyRole role = method == "teacher" ? PolicyRole::teacher : PolicyRole::student;
  PpoConfig ppo = role == PolicyRole::teacher ? profile.teacher_ppo : profile.student_ppo;
  ppo.seed = derive_seed(options.seed, {hash_name("train"), hash_name(method.c_str())});

  TrainResult result;
  std::optional<TeacherData> teacher_data;
  if (teacher) {
    DrivingEnvConfig buffer_env = profile.env;
    buffer_env.observation = DrivingObservationKind::student;
    buffer_env.privileged_teacher = true;
    auto envs = make_driving_envs(routes, buffer_env, profile.num_envs, &pool);
    ActorCriticTeacher frozen(*teacher->network, /*privileged=*/true);
    const auto t0 = Clock::now();
    teacher_data = fill_teacher_buffer(*envs, frozen, profile.tadpo.teacher_steps_per_env, ppo.gamma, ppo.gae_lambda,
                                       derive_seed(ppo.seed, {hash_name("teacher-buffer")}));
    result.teacher_buffer_steps = teacher_data->buffer.size();
    const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    int successes = 0;
    for (const EpisodeSummary& e : teacher_data->episodes) successes += e.success ? 1 : 0;
    char line[200];
    std::snprintf(line, sizeof line, "teacher buffer: %lld steps in %.1f s (%.0f steps/s), %zu episodes, %d successes",
                  result.teacher_buffer_steps, seconds, result.teacher_buffer_steps / std::max(seconds, 1e-9),
                  teacher_data->episodes.size(), successes);
    say(progress, line);
  }

  DrivingEnvConfig env_config = profile.env;
  env_config.observation = role == PolicyRole::teacher ? DrivingObservationKind::teacher : DrivingObservationKind::student;
  env_config.privileged_teacher = false;
  auto envs = make_driving_envs(routes, env_config, profile.num_envs, &pool);
  const ActorCriticConfig network_config =
      role == PolicyRole::teacher ? profile.teacher_network : profile.student_network;
  ActorCritic policy(envs->layout(), 2, network_config, derive_seed(ppo.seed, {hash_name("network")}));
  PpoTrainer trainer(*envs, policy, ppo);
  if (teacher_data) trainer.set_teacher_data(std::move(*teacher_data), profile.tadpo);

  nlohmann::json run = {{"method", method}, {"seed", options.seed}, {"profile", to_json(profile)}};
  if (teacher) run["teacher_checkpoint"] = teacher_file.string();
  const auto save = [&](long long steps) {
    nn::TrainingMetadata metadata;
    metadata.method = method;
    metadata.seed = options.seed;
    metadata.steps = steps;
    metadata.extra = {{"profile", profile.name}, {"ppo", to_json(ppo)}};
    if (teacher) metadata.extra["tadpo"] = to_json(profile.tadpo);
    save_driving_policy(out / "policy.ckpt", policy, role, profile.env.inputs, metadata);
  };
  result.last = train_loop(trainer, profile, method + " (seed " + std::to_string(options.seed) + ")", out, save,
                           progress);
  result.env_steps = trainer.env_steps();
  result.checkpoint = out / "policy.ckpt";
  result.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  run["env_steps"] = result.env_steps;
  run["teacher_buffer_steps"] = result.teacher_buffer_steps;
  run["wall_time_s"] = result.seconds;
  run["final_return"] = result.last.episodic_return;
  run["final_success_rate"] = result.last.success_rate;
  write_file_atomic(out / "run.json", run.dump(2) + "\n");
  say(progress, "wrote " + result.checkpoint.string() + ", training.csv, learning_curve.png, run.json");
  return result;
}

}  // namespace offroad::learning
