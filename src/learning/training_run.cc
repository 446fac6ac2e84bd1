#include "learning/training_run.h"

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>

#include "core/json_reader.h"
#include "core/machine.h"
#include "core/paths.h"
#include "core/random.h"
#include "core/run_folder.h"
#include "learning/training_pipeline.h"
#include "offroad/error.h"

namespace offroad::learning {

namespace {
using Clock = std::chrono::steady_clock;

std::string hex_hash(const std::string& bytes) {
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(hash_bytes(bytes)));
  return text;
}

// Tests only (docs/learning.md, "Resuming a training run"): OFFROAD_TRAIN_KILL_AFTER_ITERATION=k
// kills the process with SIGKILL right after iteration k (and its checkpoint, if one is due), as a
// lost machine would stop it.
void kill_if_asked(long long iteration) {
  const char* after = std::getenv("OFFROAD_TRAIN_KILL_AFTER_ITERATION");
  if (after && std::atoll(after) == iteration) std::raise(SIGKILL);
}
}  // namespace

std::filesystem::path resume_state_file(const std::filesystem::path& run_folder) {
  return run_folder / "resume" / "state.ckpt";
}

TrainingRun::TrainingRun(const TrainOptions& options, const TrainingMethod& method, std::ostream* progress)
    : options_(options), method_(method), progress_(progress), start_(Clock::now()) {
  const std::string& name = method_.name;
  if (!options_.resume.empty()) adopt_resume_state();
  else if (options_.keep_every < 0) options_.keep_every = kDefaultKeepEvery;
  if (!options_.teacher_base.empty() && method_.role != PolicyRole::teacher)
    throw InputError("train: --teacher-base applies to the teacher only, not " + name);
  profile_ = train_profile(options_.profile);
  if (!options_.teacher_base.empty()) {
    if (options_.teacher_base != "none" && options_.teacher_base != "pid")
      throw InputError("train: --teacher-base must be none or pid, not \"" + options_.teacher_base + "\"");
    profile_.env.inputs.teacher_base = options_.teacher_base == "pid" ? TeacherBase::pid : TeacherBase::none;
  }
  if (!options_.resume.empty()) out_ = options_.resume;
  else out_ = options_.out.empty() ? default_run_dir(name, options_.seed) : options_.out;
  seed_ = derive_seed(options_.seed, {hash_name("train"), hash_name(name.c_str())});

  // the teacher and the observation config it was trained with, checked before any work
  if (method_.learns_from_teacher) {
    teacher_file_ = options_.teacher.empty() ? default_checkpoint("teacher") : options_.teacher;
    teacher_ = load_driving_policy(teacher_file_, PolicyRole::teacher);
    teacher_hash_ = hex_hash(read_file(teacher_file_));
    profile_.env.inputs = teacher_->inputs;
    say("teacher: " + teacher_file_.string() + " (" + std::to_string(teacher_->metadata.steps) + " steps)");
  }
  apply_student_base(options_, profile_);
  if (options_.checkpoint_every > 0) profile_.checkpoint_every = options_.checkpoint_every;
  apply_total_steps();
  profile_at_start_ = to_json(profile_);
  if (resumed_) check_resumed_run();
  else prepare_run_folder(options_, out_);

  // this segment of the run (a resumed run continues the segments its state records)
  if (resumed_) segments_ = resumed_->value("run")["segments"].raw();
  segments_.push_back({{"hostname", host_name()},
                       {"cpu_model", cpu_model()},
                       {"revision", nn::default_git_revision()},
                       {"started", nn::utc_timestamp()},
                       {"ended", nullptr},
                       {"env_steps_start", resumed_ ? resumed_->value("run")["env_steps"].integer(0) : 0},
                       {"env_steps_end", nullptr}});

  routes_ = std::make_shared<const std::vector<DrivingRoute>>(profile_routes(profile_.routes));
  say(name + " [" + profile_.name + ", seed " + std::to_string(options_.seed) + "]: " +
      std::to_string(routes_->size()) + " routes, " + std::to_string(profile_.num_envs) + " envs on " +
      std::to_string(profile_.threads) + " threads -> " + out_.string());
  pool_ = std::make_unique<ThreadPool>(profile_.threads);
}

void TrainingRun::adopt_resume_state() {
  namespace fs = std::filesystem;
  const fs::path dir = options_.resume;
  if (!method_.resumable) {
    std::string resumable;
    for (const TrainingMethod& m : training_method_table())
      if (m.resumable) resumable += (resumable.empty() ? "" : ", ") + m.name;
    throw InputError("train: " + method_.name + " runs cannot be resumed yet (--resume continues " + resumable +
                     "); train it again from the start with --overwrite");
  }
  if (options_.overwrite) throw InputError("train: --resume continues the run in its folder; --overwrite would replace it");
  if (!options_.out.empty() && options_.out != dir)
    throw InputError("train: --resume continues the run in its own folder; --out does not apply");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw InputError(dir.string() + ": no such run folder to resume");
  const fs::path file = resume_state_file(dir);
  if (!fs::exists(file, ec)) {
    const std::string held = describe_run_folder(dir);
    throw InputError(file.string() + ": no resume state, so " + dir.string() +
                     (held.empty() ? " holds no run to resume"
                                   : " (" + held + ") cannot be resumed: its run stopped before its first checkpoint "
                                                   "or was trained before runs could resume"));
  }
  resumed_ = rl::TrainingState::load(file);
  const JsonField run = resumed_->value("run");
  const std::string method = run["method"].string();
  if (method != method_.name)
    run["method"].fail("the run is a training of " + method + ", not " + method_.name + " (continue it with `offroad train " +
                       method + " --resume " + dir.string() + "`)");
  options_.profile = run["profile_name"].string();
  options_.seed = run["seed"].unsigned_integer();
  options_.teacher_base = run["teacher_base"].string();
  options_.student_base = run["student_base"].string();
  options_.student_sensor = run["student_sensor"].string();
  options_.student_guidance = run["student_guidance"].string();
  if (options_.teacher.empty()) options_.teacher = run["teacher"].string();
  if (options_.checkpoint_every <= 0) options_.checkpoint_every = static_cast<int>(run["checkpoint_every"].integer(1));
  // a state written before runs kept checkpoints keeps none unless asked
  if (options_.keep_every < 0) options_.keep_every = run.has("keep_every") ? run["keep_every"].integer(0) : 0;
}

void TrainingRun::check_resumed_run() const {
  const JsonField run = resumed_->value("run");
  if (run["teacher_hash"].string() != teacher_hash_)
    run["teacher_hash"].fail("the teacher checkpoint " + teacher_file_.string() +
                             " is not the one the run learned from (its contents differ), so the refilled teacher "
                             "buffer would differ; pass the run's teacher with --teacher");
  // the profile of this build, the run's length and checkpoint interval aside
  const auto comparable = [](nlohmann::json profile) {
    for (const char* config : {"teacher_ppo", "student_ppo", "sac"}) profile[config].erase("total_steps");
    profile.erase("checkpoint_every");
    // tdmpc does not resume, so no resume state needs its settings (and states written before they
    // existed stay comparable)
    profile.erase("tdmpc");
    profile.erase("tdmpc_network");
    return profile;
  };
  const nlohmann::json patch = nlohmann::json::diff(comparable(run["profile"].raw()), comparable(profile_at_start_));
  if (!patch.empty())
    run["profile"].fail("the " + profile_.name + " profile of this build differs from the one the run was started with (at " +
                        patch.front().value("path", std::string("/")) + "), so it cannot continue exactly");
}

long long* TrainingRun::run_length() {
  if (method_.name == "teacher") return &profile_.teacher_ppo.total_steps;
  if (method_.name == "tadpo" || method_.name == "ppo" || method_.name == "ppo+bc") return &profile_.student_ppo.total_steps;
  if (method_.name == "sac" || method_.name == "sac+teacher") return &profile_.sac.total_steps;
  if (method_.name == "tdmpc") return &profile_.tdmpc.total_steps;
  return nullptr;
}

void TrainingRun::apply_total_steps() {
  long long* total = run_length();
  if (options_.total_steps > 0 && !total)
    throw InputError("train: --total-steps does not apply to " + method_.name +
                     " (it trains for its profile's epochs or gradient steps, not a number of env steps)");
  if (!resumed_) {
    if (options_.total_steps > 0) *total = options_.total_steps;
    total_steps_ = total ? *total : 0;
    return;
  }
  const JsonField run = resumed_->value("run");
  const long long done = run["env_steps"].integer(0), iterations = run["iteration"].integer(0);
  if (!total) {
    // bc, dagger, iql: the run's length is the profile's epochs, iterations or gradient steps
    const long long planned = run["total_iterations"].integer(1);
    if (iterations >= planned)
      throw InputError("train: the run in " + options_.resume.string() + " is complete (" + std::to_string(iterations) +
                       " of " + std::to_string(planned) + " iterations); " + method_.name +
                       " trains for its profile's epochs or gradient steps, so there is nothing to continue");
    total_steps_ = 0;
    return;
  }
  const long long wanted = options_.total_steps > 0 ? options_.total_steps : run["total_steps"].integer(1);
  if (wanted < done)
    throw InputError("train: --total-steps " + std::to_string(wanted) + " is below the " + std::to_string(done) +
                     " env steps the run in " + options_.resume.string() + " has done");
  const rl::PpoConfig& ppo = method_.role == PolicyRole::teacher ? profile_.teacher_ppo : profile_.student_ppo;
  const int steps_per_env = total == &profile_.sac.total_steps ? profile_.sac.steps_per_env : ppo.steps_per_env;
  const long long per_iteration = static_cast<long long>(steps_per_env) * profile_.num_envs;
  if (std::max(1LL, wanted / per_iteration) <= iterations)
    throw InputError("train: the run in " + options_.resume.string() + " is complete at " + std::to_string(done) +
                     " env steps (" + std::to_string(iterations) + " iterations of " + std::to_string(per_iteration) +
                     "); train it further with --total-steps N, N at least " + std::to_string(done + per_iteration));
  *total = wanted;
  total_steps_ = wanted;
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
                                     const std::function<void()>& save, const std::string& title, rl::CurveAxis axis,
                                     const Resumable* resumable) {
  std::vector<rl::IterationStats> kept;
  if (resumed_) {
    OFFROAD_CHECK(resumable, "a resumed run's recipe gave loop() nothing to restore");
    const auto t0 = Clock::now();
    resumable->restore(*resumed_);
    const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    const JsonField log = resumed_->value("log");
    for (size_t i = 0; i < log.size(); ++i) kept.push_back(rl::iteration_stats_from_json(log.at(i)));
    char restored[64];
    std::snprintf(restored, sizeof restored, "; learner, envs and data restored in %.1f s", seconds);
    say("resumed " + resume_state_file(out_).string() + " at iteration " + std::to_string(kept.size()) + " (" +
        std::to_string(kept.empty() ? 0 : kept.back().env_steps) + " env steps" + restored + ")");
  }
  rl::TrainingLog log(out_ / "training.csv", kept);
  rl::IterationStats last = kept.empty() ? rl::IterationStats{} : kept.back();
  const long long keep = std::max(0LL, options_.keep_every);
  for (long long i = static_cast<long long>(kept.size()); i < total; ++i) {
    const long long before = last.env_steps;
    last = iterate();
    log.append(last);
    say(line(last, i));
    // the first iteration at or past a multiple of keep_every also keeps a copy
    const bool keep_now = keep > 0 && last.env_steps / keep > before / keep;
    const bool checkpoint_now = (i + 1) % profile_.checkpoint_every == 0 || i + 1 == total;
    if (keep_now || checkpoint_now) save();
    if (keep_now) keep_checkpoint(last.env_steps);
    if (checkpoint_now) {
      if (resumable) save_resume_state(log.history(), total, *resumable);
      rl::write_learning_curve(log.history(), title, out_ / "learning_curve.png", axis);
    }
    kill_if_asked(i + 1);
  }
  return last;
}

rl::IterationStats TrainingRun::loop(long long total, long long total_steps,
                                     const std::function<rl::IterationStats()>& iterate,
                                     const std::function<void()>& save, const Resumable* resumable) {
  return loop(
      total, iterate,
      [&](const rl::IterationStats& stats, long long) { return rl::progress_line(stats, total, total_steps); }, save,
      method_.name + " (seed " + std::to_string(options_.seed) + ")", rl::CurveAxis::env_steps, resumable);
}

nlohmann::json TrainingRun::run_values() const {
  return {{"method", method_.name},
          {"seed", options_.seed},
          {"profile_name", options_.profile},
          {"teacher_base", options_.teacher_base},
          {"student_base", options_.student_base},
          {"student_sensor", options_.student_sensor},
          {"student_guidance", options_.student_guidance},
          {"teacher", teacher_file_.string()},
          {"teacher_hash", teacher_hash_},
          {"checkpoint_every", profile_.checkpoint_every},
          {"keep_every", options_.keep_every},
          {"total_steps", total_steps_},
          {"profile", profile_at_start_}};
}

void TrainingRun::save_resume_state(const std::vector<rl::IterationStats>& history, long long total,
                                    const Resumable& resumable) {
  const long long env_steps = history.empty() ? 0 : history.back().env_steps;
  segments_.back()["ended"] = nn::utc_timestamp();
  segments_.back()["env_steps_end"] = env_steps;
  rl::TrainingState state;
  nlohmann::json run = run_values();
  run["iteration"] = history.size();
  run["total_iterations"] = total;
  run["env_steps"] = env_steps;
  run["segments"] = segments_;
  state.values()["run"] = std::move(run);
  nlohmann::json log = nlohmann::json::array();
  for (const rl::IterationStats& stats : history) log.push_back(rl::to_json(stats));
  state.values()["log"] = std::move(log);
  resumable.save(state);
  std::error_code ec;
  std::filesystem::create_directories(resume_state_file(out_).parent_path(), ec);
  if (ec) throw InputError(resume_state_file(out_).parent_path().string() + ": cannot create the folder: " + ec.message());
  state.save(resume_state_file(out_));
}

void TrainingRun::keep_checkpoint(long long env_steps) const {
  namespace fs = std::filesystem;
  const fs::path folder = kept_checkpoint_folder(out_);
  const fs::path file = folder / ("policy-" + std::to_string(env_steps) + ".ckpt");
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec) throw InputError(folder.string() + ": cannot create the kept checkpoints' folder: " + ec.message());
  // through a temporary file, so that a copy interrupted half-way is never taken for a checkpoint
  const fs::path part = folder / ("policy-" + std::to_string(env_steps) + ".ckpt.tmp.part");
  fs::copy_file(out_ / "policy.ckpt", part, fs::copy_options::overwrite_existing, ec);
  if (!ec) fs::rename(part, file, ec);
  if (ec) throw InputError(file.string() + ": cannot keep the checkpoint: " + ec.message());
  say("kept " + file.string());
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
  segments_.back()["ended"] = nn::utc_timestamp();
  segments_.back()["env_steps_end"] = result.env_steps;
  record_["segments"] = segments_;
  record_["keep_every"] = options_.keep_every;
  nlohmann::json kept_steps = nlohmann::json::array();
  for (const auto& [steps, file] : kept_checkpoints(out_)) kept_steps.push_back(steps);
  record_["kept_checkpoints"] = kept_steps;
  write_file_atomic(out_ / "run.json", record_.dump(2) + "\n");
  say("wrote " + result.checkpoint.string() + ", training.csv, learning_curve.png, run.json");
  return result;
}

void TrainingRun::say(const std::string& line) const {
  if (progress_) *progress_ << line << std::endl;
}

}  // namespace offroad::learning
