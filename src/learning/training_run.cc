#include "learning/training_run.h"

#include <algorithm>
#include <cstdio>

#include "core/paths.h"
#include "core/random.h"
#include "learning/training_pipeline.h"
#include "offroad/error.h"

namespace offroad::learning {

namespace {
using Clock = std::chrono::steady_clock;
}  // namespace

TrainingRun::TrainingRun(const TrainOptions& options, const TrainingMethod& method, std::ostream* progress)
    : options_(options), method_(method), progress_(progress), start_(Clock::now()) {
  const std::string& name = method_.name;
  if (!options_.teacher_base.empty() && method_.role != PolicyRole::teacher)
    throw InputError("train: --teacher-base applies to the teacher only, not " + name);
  profile_ = train_profile(options_.profile);
  if (!options_.teacher_base.empty()) {
    if (options_.teacher_base != "none" && options_.teacher_base != "pid")
      throw InputError("train: --teacher-base must be none or pid, not \"" + options_.teacher_base + "\"");
    profile_.env.inputs.teacher_base = options_.teacher_base == "pid" ? TeacherBase::pid : TeacherBase::none;
  }
  out_ = options_.out.empty() ? default_run_dir(name, options_.seed) : options_.out;
  seed_ = derive_seed(options_.seed, {hash_name("train"), hash_name(name.c_str())});

  // the teacher and the observation config it was trained with, checked before any work
  if (method_.learns_from_teacher) {
    teacher_file_ = options_.teacher.empty() ? default_checkpoint("teacher") : options_.teacher;
    teacher_ = load_driving_policy(teacher_file_, PolicyRole::teacher);
    profile_.env.inputs = teacher_->inputs;
    say("teacher: " + teacher_file_.string() + " (" + std::to_string(teacher_->metadata.steps) + " steps)");
  }
  apply_student_base(options_, profile_);
  prepare_run_folder(options_, out_);

  routes_ = std::make_shared<const std::vector<DrivingRoute>>(profile_routes(profile_.routes));
  say(name + " [" + profile_.name + ", seed " + std::to_string(options_.seed) + "]: " +
      std::to_string(routes_->size()) + " routes, " + std::to_string(profile_.num_envs) + " envs on " +
      std::to_string(profile_.threads) + " threads -> " + out_.string());
  pool_ = std::make_unique<ThreadPool>(profile_.threads);
}

const std::string& TrainingRun::name() const { return method_.name; }

uint64_t TrainingRun::seed_for(const char* purpose) const { return derive_seed(seed_, {hash_name(purpose)}); }

const rl::ActorCritic* TrainingRun::teacher() const { return teacher_ ? &teacher_->actor_critic() : nullptr; }

std::unique_ptr<rl::ThreadedVecEnv> TrainingRun::envs(DrivingObservationKind observation, bool privileged_teacher) {
  DrivingEnvConfig config = profile_.env;
  config.observation = observation;
  config.privileged_teacher = privileged_teacher;
  return make_driving_envs(routes_, config, profile_.num_envs, pool_.get());
}

rl::TeacherData TrainingRun::fill_teacher_buffer(int steps_per_env, double gamma, double lambda) {
  OFFROAD_CHECK(teacher_, "fill_teacher_buffer() of a method that does not learn from the teacher");
  auto buffer_envs = envs(DrivingObservationKind::student, /*privileged_teacher=*/true);
  rl::ActorCriticTeacher frozen(*teacher(), /*privileged=*/true);
  const auto t0 = Clock::now();
  rl::TeacherData data =
      rl::fill_teacher_buffer(*buffer_envs, frozen, steps_per_env, gamma, lambda, seed_for("teacher-buffer"));
  const long long steps = data.buffer.size();
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  int successes = 0;
  for (const rl::EpisodeSummary& e : data.episodes) successes += e.success ? 1 : 0;
  char line[200];
  std::snprintf(line, sizeof line, "teacher buffer: %lld steps in %.1f s (%.0f steps/s), %zu episodes, %d successes",
                steps, seconds, steps / std::max(seconds, 1e-9), data.episodes.size(), successes);
  say(line);
  teacher_buffer_steps_ = steps;
  return data;
}

rl::IterationStats TrainingRun::loop(long long total, const std::function<rl::IterationStats()>& iterate,
                                     const std::function<std::string(const rl::IterationStats&, long long i)>& line,
                                     const std::function<void()>& save, const std::string& title, rl::CurveAxis axis) {
  rl::TrainingLog log(out_ / "training.csv");
  rl::IterationStats last;
  for (long long i = 0; i < total; ++i) {
    last = iterate();
    log.append(last);
    say(line(last, i));
    if ((i + 1) % profile_.checkpoint_every == 0 || i + 1 == total) {
      save();
      rl::write_learning_curve(log.history(), title, out_ / "learning_curve.png", axis);
    }
  }
  return last;
}

rl::IterationStats TrainingRun::loop(long long total, long long total_steps,
                                     const std::function<rl::IterationStats()>& iterate,
                                     const std::function<void()>& save) {
  return loop(
      total, iterate,
      [&](const rl::IterationStats& stats, long long) { return rl::progress_line(stats, total, total_steps); }, save,
      method_.name + " (seed " + std::to_string(options_.seed) + ")");
}

void TrainingRun::save_policy(const rl::Policy& policy, PolicyRole role, long long steps, nlohmann::json extra,
                              const std::vector<std::pair<std::string, const nn::Module*>>& training_state) const {
  nn::TrainingMetadata metadata;
  metadata.method = method_.name;
  metadata.seed = options_.seed;
  metadata.steps = steps;
  metadata.extra = std::move(extra);
  metadata.extra["profile"] = profile_.name;
  save_driving_policy(out_ / "policy.ckpt", policy, role, profile_.env.inputs, std::move(metadata), training_state);
}

TrainResult TrainingRun::finish(TrainResult result) {
  result.checkpoint = out_ / "policy.ckpt";
  result.teacher_buffer_steps = teacher_buffer_steps_;
  result.seconds = std::chrono::duration<double>(Clock::now() - start_).count();
  record_["method"] = method_.name;
  record_["seed"] = options_.seed;
  record_["profile"] = to_json(profile_);
  if (teacher_) record_["teacher_checkpoint"] = teacher_file_.string();
  record_["env_steps"] = result.env_steps;
  record_["teacher_buffer_steps"] = result.teacher_buffer_steps;
  record_["wall_time_s"] = result.seconds;
  record_["final_return"] = result.last.episodic_return;
  record_["final_success_rate"] = result.last.success_rate;
  write_file_atomic(out_ / "run.json", record_.dump(2) + "\n");
  say("wrote " + result.checkpoint.string() + ", training.csv, learning_curve.png, run.json");
  return result;
}

void TrainingRun::say(const std::string& line) const {
  if (progress_) *progress_ << line << std::endl;
}

}  // namespace offroad::learning
