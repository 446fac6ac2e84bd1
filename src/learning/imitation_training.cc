#include "learning/imitation_training.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <functional>

#include "core/paths.h"
#include "core/random.h"
#include "rl/bc.h"
#include "rl/dagger.h"
#include "rl/iql.h"
#include "learning/policy_checkpoint.h"
#include "rl/teacher_buffer.h"
#include "offroad/error.h"

namespace offroad::learning {

namespace {

using Clock = std::chrono::steady_clock;

void say(std::ostream* progress, const std::string& line) {
  if (progress) *progress << line << std::endl;
}

// The deterministic student drives the envs between offline updates; episodes run on across
// calls (the policy changes under them, as it would for a rolling evaluation).
class StudentEvaluation {
 public:
  StudentEvaluation(VecEnv& env, int steps_per_env, uint64_t seed, int window = 100)
      : env_(env), steps_per_env_(steps_per_env), window_(window) {
    if (steps_per_env_ > 0) observations_ = env_.reset_all(seed);
  }

  void run(const ActorCritic& policy, IterationStats& stats) {
    if (steps_per_env_ <= 0) return;
    const auto t0 = Clock::now();
    for (int t = 0; t < steps_per_env_; ++t) {
      VecStep step = env_.step(policy.act_deterministic(observations_));
      for (const EpisodeSummary& e : step.finished) {
        recent_.push_back(e);
        if (static_cast<int>(recent_.size()) > window_) recent_.pop_front();
        ++episodes_;
      }
      observations_ = std::move(step.observations);
    }
    const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    stats.episodes = episodes_;
    stats.steps_per_second = seconds > 0 ? double(steps_per_env_) * env_.num_envs() / seconds : 0.0;
    if (recent_.empty()) return;
    double ret = 0, len = 0, succ = 0;
    for (const EpisodeSummary& e : recent_) ret += e.episode_return, len += e.length, succ += e.success ? 1 : 0;
    stats.episodic_return = ret / recent_.size();
    stats.episodic_length = len / recent_.size();
    stats.success_rate = succ / recent_.size();
  }

 private:
  VecEnv& env_;
  int steps_per_env_, window_;
  ObservationBatch observations_;
  std::deque<EpisodeSummary> recent_;
  long long episodes_ = 0;
};

std::string cell(double v) {
  if (!std::isfinite(v)) return "-";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.4g", v);
  return buffer;
}

std::string progress(const std::string& method, const IterationStats& s, long long total, long long gradient_steps,
                     double elapsed_s) {
  const double eta = s.iteration > 0 ? elapsed_s / s.iteration * double(total - s.iteration) : 0.0;
  const long long e = static_cast<long long>(eta + 0.5);
  char buffer[320];
  std::snprintf(buffer, sizeof buffer,
                "iter %lld/%lld | gradient steps %lld | env steps %lld | %s %s | return %s | success %s | %.0f steps/s | "
                "ETA %lld:%02lld:%02lld",
                s.iteration, total, gradient_steps, s.env_steps, method == "iql" ? "policy_loss" : "bc_loss",
                cell(method == "iql" ? s.policy_loss : s.bc_loss).c_str(), cell(s.episodic_return).c_str(),
                cell(s.success_rate).c_str(), std::isfinite(s.steps_per_second) ? s.steps_per_second : 0.0, e / 3600,
                (e / 60) % 60, e % 60);
  return buffer;
}

}  // namespace

TrainResult run_imitation_training(const TrainOptions& options, TrainProfile profile, std::ostream* out_stream) {
  const std::string& method = options.method;
  if (method != "bc" && method != "dagger" && method != "iql")
    throw InputError("train: run_imitation_training got method \"" + method + "\" (known: bc, dagger, iql)");
  const auto start = Clock::now();
  const std::filesystem::path out = options.out.empty() ? default_run_dir(method, options.seed) : options.out;
  prepare_run_folder(options, out);
  const uint64_t seed = derive_seed(options.seed, {hash_name("train"), hash_name(method.c_str())});
  BcConfig bc = profile.bc;
  DaggerConfig dagger = profile.dagger;
  IqlConfig iql = profile.iql;
  bc.seed = dagger.seed = iql.seed = seed;
  validate(bc);
  validate(dagger);
  validate(iql);

  // the teacher and the observation config it was trained with, checked before any work
  const std::filesystem::path teacher_file =
      options.teacher.empty() ? default_checkpoint("teacher") : options.teacher;
  const DrivingPolicy teacher = load_driving_policy(teacher_file, PolicyRole::teacher);
  profile.env.inputs = teacher.inputs;
  apply_student_base(options, profile);
  say(out_stream, "teacher: " + teacher_file.string() + " (" + std::to_string(teacher.metadata.steps) + " steps)");

  const auto routes = std::make_shared<const std::vector<DrivingRoute>>(profile_routes(profile.routes));
  say(out_stream, method + " [" + profile.name + ", seed " + std::to_string(options.seed) + "]: " +
                      std::to_string(routes->size()) + " routes, " + std::to_string(profile.num_envs) + " envs on " +
                      std::to_string(profile.threads) + " threads -> " + out.string());
  ThreadPool pool(profile.threads);
  ActorCriticTeacher frozen(*teacher.network, /*privileged=*/true);
  TrainResult result;

  // bc, iql: the teacher buffer (student observations recorded while the teacher drives)
  std::optional<TeacherData> data;
  if (method != "dagger") {
    DrivingEnvConfig buffer_env = profile.env;
    buffer_env.observation = DrivingObservationKind::student;
    buffer_env.privileged_teacher = true;
    auto envs = make_driving_envs(routes, buffer_env, profile.num_envs, &pool);
    data = fill_teacher_buffer_reporting(*envs, frozen, profile.offline_teacher_steps_per_env, iql.gamma, 0.95,
                                         derive_seed(seed, {hash_name("teacher-buffer")}), out_stream);
    result.teacher_buffer_steps = data->buffer.size();
  }

  DrivingEnvConfig env_config = profile.env;
  env_config.observation = DrivingObservationKind::student;
  env_config.privileged_teacher = method == "dagger";
  auto envs = make_driving_envs(routes, env_config, profile.num_envs, &pool);
  ActorCritic policy(envs->layout(), envs->action_size(), profile.student_network,
                     derive_seed(seed, {hash_name("network")}));

  std::optional<BcTrainer> bc_trainer;
  std::optional<IqlTrainer> iql_trainer;
  std::optional<DaggerTrainer> dagger_trainer;
  std::function<IterationStats()> iterate;
  long long total = 0;
  nlohmann::json config;
  if (method == "bc") {
    bc_trainer.emplace(policy, data->buffer.observations, data->buffer.actions, bc);
    iterate = [&] { return bc_trainer->iterate(); };
    total = bc_trainer->total_iterations();
    config = to_json(bc);
  } else if (method == "iql") {
    iql_trainer.emplace(policy, *data, iql);
    iterate = [&] { return iql_trainer->iterate(); };
    total = iql_trainer->total_iterations();
    config = to_json(iql);
  } else {
    dagger_trainer.emplace(*envs, policy, frozen, dagger);
    iterate = [&] { return dagger_trainer->iterate(); };
    total = dagger_trainer->total_iterations();
    config = to_json(dagger);
  }
  StudentEvaluation evaluation(*envs, method == "dagger" ? 0 : profile.evaluation_steps_per_env,
                               derive_seed(seed, {hash_name("evaluation-envs")}));

  nlohmann::json run = {{"method", method},
                        {"seed", options.seed},
                        {"profile", to_json(profile)},
                        {method, config},
                        {"teacher_checkpoint", teacher_file.string()}};
  long long gradient_steps = 0;
  const auto save = [&](long long steps) {
    nn::TrainingMetadata metadata;
    metadata.method = method;
    metadata.seed = options.seed;
    metadata.steps = steps;
    metadata.extra = {{"profile", profile.name}, {method, config}, {"gradient_steps", gradient_steps}};
    save_driving_policy(out / "policy.ckpt", policy, PolicyRole::student, profile.env.inputs, metadata);
  };

  TrainingLog log(out / "training.csv");
  const CurveAxis axis = method == "dagger" ? CurveAxis::env_steps : CurveAxis::gradient_steps;
  const std::string title =
      method + " (seed " + std::to_string(options.seed) + ")" +
      (method == "dagger" ? ": mixture episodes vs env steps"
                          : ": eval episodes vs gradient steps (buffer " + std::to_string(result.teacher_buffer_steps) +
                                ")");
  for (long long i = 0; i < total; ++i) {
    result.last = iterate();
    evaluation.run(policy, result.last);
    gradient_steps += result.last.student_minibatches + result.last.teacher_minibatches;
    log.append(result.last);
    std::string line = progress(method, result.last, total, gradient_steps,
                                std::chrono::duration<double>(Clock::now() - start).count());
    if (dagger_trainer)
      line += " | beta " + cell(dagger_trainer->beta(i)) + ", teacher share " + cell(dagger_trainer->last_teacher_share());
    say(out_stream, line);
    if ((i + 1) % profile.checkpoint_every == 0 || i + 1 == total) {
      save(dagger_trainer ? dagger_trainer->env_steps() : gradient_steps);
      write_learning_curve(log.history(), title, out / "learning_curve.png", axis);
    }
  }
  result.env_steps = dagger_trainer ? dagger_trainer->env_steps() : 0;
  result.checkpoint = out / "policy.ckpt";
  result.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  run["env_steps"] = result.env_steps;
  run["gradient_steps"] = gradient_steps;
  run["teacher_buffer_steps"] = result.teacher_buffer_steps;
  run["wall_time_s"] = result.seconds;
  run["final_return"] = result.last.episodic_return;
  run["final_success_rate"] = result.last.success_rate;
  if (bc_trainer) run["final_dataset_bc_loss"] = bc_trainer->dataset_loss();
  if (dagger_trainer) {
    nlohmann::json betas = nlohmann::json::array();
    for (long long i = 0; i < total; ++i) betas.push_back(dagger_trainer->beta(i));
    run["beta_schedule"] = betas;
  }
  write_file_atomic(out / "run.json", run.dump(2) + "\n");
  say(out_stream, "wrote " + result.checkpoint.string() + ", training.csv, learning_curve.png, run.json");
  return result;
}

}  // namespace offroad::learning
