#include "learning/training_options.h"

#include <algorithm>

#include "core/run_folder.h"
#include "learning/training_pipeline.h"
#include "offroad/error.h"
#include "scenario/seed_audit.h"
#include "scenario/suite.h"

namespace offroad::learning {

namespace {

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
  p.env.inputs.teacher_base = TeacherBase::pid;
  p.teacher_ppo.steps_per_env = 64;
  p.teacher_ppo.total_steps = 4LL * 64 * 3;
  p.teacher_ppo.minibatch_size = 128;
  p.teacher_ppo.epochs = 4;
  p.student_ppo.steps_per_env = 32;
  p.student_ppo.total_steps = 4LL * 32 * 2;
  p.student_ppo.minibatch_size = 64;
  p.student_ppo.epochs = 2;
  p.tadpo.teacher_steps_per_env = 32;
  // SAC: 2 iterations of 4 x 32 steps; the 256-transition buffer (sac+teacher: 128 of them the
  // teacher's) wraps in the second, and an update every VecEnv step after the first 64 steps.
  p.sac.total_steps = 4LL * 32 * 2;
  p.sac.steps_per_env = 32;
  p.sac.replay_capacity = 256;
  p.sac.batch_size = 32;
  p.sac.learning_starts = 64;
  p.sac.updates_per_step = 0.25;
  p.sac_network.actor_hidden = {64, 64};
  p.sac_network.critic_hidden = {64, 64};
  // TD-MPC: SAC's quick schedule (2 iterations of 4 x 32 steps, a 256-transition buffer, updates
  // from step 64) with small networks and a small planner, so the whole pipeline runs in seconds.
  p.tdmpc.total_steps = 4LL * 32 * 2;
  p.tdmpc.steps_per_env = 32;
  p.tdmpc.replay_capacity = 256;
  p.tdmpc.batch_size = 16;
  p.tdmpc.learning_starts = 64;
  p.tdmpc.updates_per_step = 0.25;
  p.tdmpc.horizon = 3;
  p.tdmpc.planner.horizon = 3;
  p.tdmpc.planner.iterations = 2;
  p.tdmpc.planner.samples = 32;
  p.tdmpc.planner.policy_samples = 8;
  p.tdmpc.planner.elites = 8;
  p.tdmpc_network.latent_size = 16;
  p.tdmpc_network.encoder_hidden = {32};
  p.tdmpc_network.hidden = {32, 32};
  // ppo+bc as tadpo; bc / iql: a 128-step teacher buffer, 2 logged iterations each with 16
  // evaluation steps per env; dagger: 2 iterations of 4 x 32 steps
  p.ppo_bc.teacher_steps_per_env = 32;
  p.offline_teacher_steps_per_env = 32;
  p.evaluation_steps_per_env = 16;
  p.bc.epochs = 2;
  p.bc.minibatch_size = 64;
  p.dagger.iterations = 2;
  p.dagger.steps_per_env = 32;
  p.dagger.epochs = 2;
  p.dagger.minibatch_size = 64;
  p.iql.gradient_steps = 20;
  p.iql.steps_per_iteration = 10;
  p.iql.minibatch_size = 64;
  p.iql.critic_hidden = {64, 64};
  // gps: as dagger, 2 iterations of 4 x 32 steps
  p.gps.iterations = 2;
  p.gps.steps_per_env = 32;
  p.gps.epochs = 2;
  p.gps.minibatch_size = 64;
  p.checkpoint_every = 1;
  return p;
}

// Sized so each run fits the 45-minute budget on two cores at the measured throughput
// (docs/learning.md: teacher ~450 env steps/s idle, 310 average over the committed run on a loaded
// machine; student env ~290 steps/s with rendering before updates). The student's 250k steps are
// what the committed TADPO and PPO checkpoints were trained with: the same budget for both.
TrainProfile full_profile() {
  TrainProfile p;
  p.name = "full";
  p.routes.train_suite = true;
  p.routes.random_count = 50;
  p.routes.random_terrains = 10;
  p.routes.random_preset = "hybrid";
  p.num_envs = 8;
  // a residual teacher on the PID tracker (docs/learning.md, "Teacher base"): the plain PPO teacher
  // plateaued at ~0.6-0.8 training success, the residual one starts at ~0.9
  p.env.inputs.teacher_base = TeacherBase::pid;
  p.teacher_ppo.steps_per_env = 256;
  p.teacher_ppo.total_steps = 600'000;
  p.teacher_network.actor_hidden = {128, 128};
  p.teacher_network.critic_hidden = {128, 128};
  p.teacher_network.initial_log_std = -0.5;
  p.student_ppo.steps_per_env = 256;
  p.student_ppo.total_steps = 250'000;
  p.student_network.actor_hidden = {128, 128};
  p.student_network.critic_hidden = {128, 128};
  p.student_network.initial_log_std = -0.5;
  p.tadpo.teacher_steps_per_env = 2048;
  // SAC, sized from a short run of these settings (nice -n 10, machine loaded, CPU time): a student
  // env step ~4.1-4.7 ms CPU (8 envs on the 2 threads: ~2.4 ms wall), one update ~0.10-0.19 s CPU at
  // batch 128 (0.39 s at 256; single-threaded: the CNN runs 5 forward and 2 backward passes per
  // update). 100k steps (~500 s with a 2x margin for World rebuilds) + 6 250 updates (~1 200 s) is
  // ~30 min; sac+teacher adds the 50k-step teacher buffer (~400 s, privileged env with MPPI-d and
  // the student's camera), ~37 min. Hence a low update-to-data ratio (1/16: one update every other
  // VecEnv step) - SAC here is compute-bound, not sample-bound.
  p.sac.total_steps = 100'000;
  p.sac.steps_per_env = 64;
  p.sac.replay_capacity = 100'000;
  p.sac.batch_size = 128;
  p.sac.learning_starts = 5'000;
  p.sac.updates_per_step = 1.0 / 16;
  p.sac_network.actor_hidden = {128, 128};
  p.sac_network.critic_hidden = {128, 128};
  // TD-MPC under SAC's budget rules: the same 100k env steps, 5k random seed steps, 100k buffer and
  // update-to-data ratio 1/16 at batch 128; the paper's horizon 5, rho 0.5 and loss weights, its
  // latent of 50, MLPs of 128 (SAC's width here) and a planner of 4 iterations x (256 + 25)
  // sequences with 32 elites while training (docs/learning.md, "TD-MPC": the measured cost).
  p.tdmpc.total_steps = 100'000;
  p.tdmpc.steps_per_env = 64;
  p.tdmpc.replay_capacity = 100'000;
  p.tdmpc.batch_size = 128;
  p.tdmpc.learning_starts = 5'000;
  p.tdmpc.updates_per_step = 1.0 / 16;
  p.tdmpc.planner.iterations = 4;
  p.tdmpc.planner.samples = 256;
  p.tdmpc.planner.elites = 32;
  p.tdmpc_network.encoder_hidden = {128};
  p.tdmpc_network.hidden = {128, 128};
  // The imitation baselines, sized from the measured CPU costs (one gradient step at batch 256 with
  // the CNN student: BC 0.16 s, IQL 0.20 s; /tmp timing with `nice -n 10`) and the env rates above
  // (~160 student steps/s, ~110 for the teacher-buffer / DAgger env, which adds MPPI-d and the
  // privileged observation). bc: 32k-step buffer 300 s + 40 x 128 steps 830 s + evaluation 130 s
  // ~ 21 min; iql: 300 s + 8000 steps 1580 s + evaluation 50 s ~ 32 min; dagger: 10 x 8 x 1024
  // rollout steps 745 s + 2 epochs over the growing aggregate (1760 steps) 570 s ~ 22 min (the
  // aggregate ends at 82k samples, 2.7 GB); ppo+bc: the tadpo run (one BC minibatch per student
  // minibatch, as many as TADPO's teacher minibatches at p = 0.5).
  p.ppo_bc.teacher_steps_per_env = 2048;
  p.offline_teacher_steps_per_env = 4096;
  p.evaluation_steps_per_env = 64;
  p.bc.epochs = 40;
  p.dagger.iterations = 10;
  p.dagger.steps_per_env = 1024;
  p.dagger.epochs = 2;
  p.iql.gradient_steps = 8'000;
  p.iql.steps_per_iteration = 500;
  // gps: DAgger's budget (10 iterations x 8 envs x 1024 steps, 2 epochs over the aggregate), with
  // the local MPPI (25 000 model steps) planned at every step of every env instead of the teacher
  p.gps.iterations = 10;
  p.gps.steps_per_env = 1024;
  p.gps.epochs = 2;
  p.checkpoint_every = 10;
  return p;
}

nlohmann::json routes_json(const TrainingRoutes& r) {
  return {{"train_suite", r.train_suite},       {"random_count", r.random_count},
          {"random_terrains", r.random_terrains}, {"random_preset", r.random_preset},
          {"random_min_length_m", r.random_options.min_length_m},
          {"random_max_length_m", r.random_options.max_length_m}, {"random_seed", r.random_seed}};
}

}  // namespace

std::vector<DrivingRoute> profile_routes(const TrainingRoutes& r) {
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

SeedSource profile_seed_source(const TrainProfile& profile) {
  const TrainingRoutes& r = profile.routes;
  SeedSource source{"training profile " + profile.name, {}};
  if (r.train_suite) source.uses = suite_seed_source(load_suite("train")).uses;
  if (r.random_count > 0)
    for (int k = 0; k < r.random_terrains; ++k)
      source.uses.push_back({r.random_preset + "-" + std::to_string(k), r.random_preset,
                             random_terrain_seed(r.random_seed, k), random_routes_seed(r.random_seed, k)});
  return source;
}

std::vector<std::string> train_profile_names() { return {"quick", "full"}; }

TrainProfile train_profile(const std::string& name) {
  if (name == "quick") return quick_profile();
  if (name == "full") return full_profile();
  std::string known;
  for (const auto& n : train_profile_names()) known += (known.empty() ? "" : ", ") + n;
  throw InputError("train: unknown profile \"" + name + "\" (known: " + known + ")");
}

nlohmann::json to_json(const TrainProfile& p) {
  return {{"name", p.name},
          {"routes", routes_json(p.routes)},
          {"num_envs", p.num_envs},
          {"threads", p.threads},
          {"observation", to_json(p.env.inputs)},
          {"reward", to_json(p.env.reward)},
          {"teacher_ppo", to_json(p.teacher_ppo)},
          {"teacher_network", to_json(p.teacher_network)},
          {"student_ppo", to_json(p.student_ppo)},
          {"student_network", to_json(p.student_network)},
          {"tadpo", to_json(p.tadpo)},
          {"sac", to_json(p.sac)},
          {"sac_network", to_json(p.sac_network)},
          {"tdmpc", to_json(p.tdmpc)},
          {"tdmpc_network", to_json(p.tdmpc_network)},
          {"ppo_bc", to_json(p.ppo_bc)},
          {"bc", to_json(p.bc)},
          {"dagger", to_json(p.dagger)},
          {"iql", to_json(p.iql)},
          {"offline_teacher_steps_per_env", p.offline_teacher_steps_per_env},
          {"evaluation_steps_per_env", p.evaluation_steps_per_env},
          {"checkpoint_every", p.checkpoint_every}};
}

void apply_student_base(const TrainOptions& options, TrainProfile& profile) {
  const TrainingMethod& method = training_method(options.method);
  const auto check_applies = [&](const char* flag) {
    if (method.role == PolicyRole::teacher)
      throw InputError(std::string("train: ") + flag + " applies to the student methods, not the teacher");
    if (method.fixed_student_inputs)
      throw InputError(std::string("train: ") + flag + " is not available for " + method.name + " (" +
                       method.fixed_student_inputs + ")");
  };
  if (!options.student_base.empty()) {
    check_applies("--student-base");
    if (options.student_base != "none" && options.student_base != "pid")
      throw InputError("train: --student-base must be none or pid, not \"" + options.student_base + "\"");
    profile.env.inputs.student_base = options.student_base == "pid" ? TeacherBase::pid : TeacherBase::none;
  }
  if (!options.student_sensor.empty()) {
    check_applies("--student-sensor");
    if (options.student_sensor != "depth" && options.student_sensor != "height_patch")
      throw InputError("train: --student-sensor must be depth or height_patch, not \"" + options.student_sensor + "\"");
    profile.env.inputs.student_sensor =
        options.student_sensor == "depth" ? StudentSensor::depth : StudentSensor::height_patch;
  }
  if (!options.student_guidance.empty()) {
    check_applies("--student-guidance");
    if (options.student_guidance != "sparse" && options.student_guidance != "dense")
      throw InputError("train: --student-guidance must be sparse or dense, not \"" + options.student_guidance + "\"");
    profile.env.inputs.student_guidance =
        options.student_guidance == "sparse" ? StudentGuidance::sparse : StudentGuidance::dense;
  }
  if (method.role == PolicyRole::teacher) profile.env.inputs.student_base = TeacherBase::none;
  if (profile.env.inputs.student_base == TeacherBase::pid) {
    profile.student_network.base_action_offset = student_base_offset(profile.env.inputs);
    profile.student_network.initial_log_std = std::min(profile.student_network.initial_log_std, -1.0);
  }
}

void prepare_run_folder(const TrainOptions& options, const std::filesystem::path& out) {
  if (!options.overwrite) refuse_to_replace_run(out, training_method(options.method).resumable);
  std::error_code ec;
  // the run replaced keeps none of its checkpoints: the new run's would be mixed with them
  if (options.overwrite) std::filesystem::remove_all(kept_checkpoint_folder(out), ec);
  if (ec) throw InputError(kept_checkpoint_folder(out).string() + ": cannot remove the replaced run's kept checkpoints: " +
                           ec.message());
  std::filesystem::create_directories(out, ec);
  if (ec) throw InputError(out.string() + ": cannot create the output folder: " + ec.message());
}

std::filesystem::path kept_checkpoint_folder(const std::filesystem::path& run_folder) {
  return run_folder / "checkpoints";
}

std::vector<std::pair<long long, std::filesystem::path>> kept_checkpoints(const std::filesystem::path& run_folder) {
  std::vector<std::pair<long long, std::filesystem::path>> out;
  std::error_code ec;
  const std::filesystem::path folder = kept_checkpoint_folder(run_folder);
  if (!std::filesystem::is_directory(folder, ec)) return out;
  for (const auto& entry : std::filesystem::directory_iterator(folder, ec)) {
    const std::string name = entry.path().filename().string();
    const std::string prefix = "policy-", suffix = ".ckpt";
    if (name.size() <= prefix.size() + suffix.size() || name.compare(0, prefix.size(), prefix) != 0 ||
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
      continue;
    const std::string digits = name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
    if (digits.empty() || digits.size() > 15 || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    out.emplace_back(std::stoll(digits), entry.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace offroad::learning
