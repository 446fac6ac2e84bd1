// What a training run is given and gives back - the profiles, the options of `offroad train` and
// the result - and the option steps the preamble takes (training_run.h). Defined in
// training_options.cc, next to the profiles' values.
#pragma once

#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

#include "learning/driving_env.h"
#include "rl/actor_critic.h"
#include "rl/bc.h"
#include "rl/dagger.h"
#include "rl/gps.h"
#include "rl/iql.h"
#include "rl/sac.h"
#include "rl/tdmpc.h"
#include "rl/trainer.h"
#include "scenario/seed_audit.h"

namespace offroad::learning {

/// The training routes: the train suite's and/or random ones.
struct TrainingRoutes {
  bool train_suite = true;           ///< scenarios/train.json
  int random_count = 0;              ///< plus this many random routes ...
  int random_terrains = 1;           ///< ... on this many terrains ...
  std::string random_preset = "hybrid";  ///< ... of this preset
  RouteOptions random_options;
  uint64_t random_seed = 7;          ///< fixed, so every training seed sees the same routes
};

struct TrainProfile {
  std::string name;
  TrainingRoutes routes;
  int num_envs = 8;
  int threads = 2;                   ///< env stepping threads
  DrivingEnvConfig env;              ///< observation kind and privileged flag are set per method
  rl::PpoConfig teacher_ppo;
  rl::ActorCriticConfig teacher_network;
  rl::PpoConfig student_ppo;             ///< tadpo and ppo
  rl::ActorCriticConfig student_network;
  rl::TadpoConfig tadpo;
  rl::SacConfig sac;                     ///< sac and sac+teacher (train_sac.cc)
  rl::SacNetworkConfig sac_network;
  rl::TdmpcConfig tdmpc;                 ///< tdmpc (train_tdmpc.cc)
  rl::TdmpcNetworkConfig tdmpc_network;
  rl::PpoBcConfig ppo_bc;                ///< ppo+bc (with student_ppo, student_network)
  rl::BcConfig bc;                       ///< bc, dagger, iql: the student network is student_network
  rl::DaggerConfig dagger;
  rl::IqlConfig iql;
  /// gps (train_gps.cc): the student network is student_network, the local MPPI plans at
  /// env.inputs.dense_budget. Recorded in run.json under "gps" by the recipe, not in to_json(profile):
  /// a new key there would make every resume state written before it differ from this build's profile.
  rl::GpsConfig gps;
  int offline_teacher_steps_per_env = 1024;  ///< bc, iql: the teacher buffer holds this x num_envs steps
  int evaluation_steps_per_env = 128;        ///< bc, iql: evaluation steps per env after each iteration
  int checkpoint_every = 10;         ///< iterations between intermediate checkpoints
};

/// The profile's training routes (the train suite and / or random ones); InputError if none.
std::vector<DrivingRoute> profile_routes(const TrainingRoutes& routes);

/// The seeds the profile's training routes draw from (scenario/seed_audit.h): the train suite's
/// routes, and every terrain random_routes may use with the profile's counts, whether or not it
/// ends up holding a route.
SeedSource profile_seed_source(const TrainProfile& profile);

/// The training profiles' names: quick, full.
std::vector<std::string> train_profile_names();
/// "quick" or "full"; InputError listing them otherwise.
TrainProfile train_profile(const std::string& name);
nlohmann::json to_json(const TrainProfile& profile);

struct TrainOptions {
  std::string method;                ///< teacher, tadpo, ppo, ppo+bc, bc, dagger, iql, sac, sac+teacher, tdmpc or gps
  std::string profile = "quick";
  uint64_t seed = 0;
  std::filesystem::path out;         ///< empty: default_run_dir(method, seed)
  std::filesystem::path teacher;     ///< all but teacher, ppo, sac: the teacher checkpoint (empty: baselines/teacher/seed0/policy.ckpt)
  /// teacher only: "none" or "pid" (TeacherBase); empty: the profile's.
  std::string teacher_base;
  /// student methods but sac and sac+teacher: "none" or "pid" (DrivingObservationConfig::student_base);
  /// empty: the profile's.
  std::string student_base;
  /// student methods but sac and sac+teacher: "depth" or "height_patch"
  /// (DrivingObservationConfig::student_sensor); empty: the profile's (depth).
  std::string student_sensor;
  /// student methods but sac and sac+teacher: "sparse" or "dense" (StudentGuidance); empty: sparse.
  std::string student_guidance;
  /// Replace the training already in `out`. Without it, a folder that holds a run (a run.json,
  /// policy.ckpt or training.csv) is refused: the bundled checkpoints are never trained over by
  /// accident.
  bool overwrite = false;
  /// Continue the run in this folder from its last checkpoint (its resume/state.ckpt), with the
  /// options it was started with (docs/learning.md, "Resuming a training run"). Empty: a new run.
  std::filesystem::path resume;
  /// > 0: the run's length in env steps (the method's total_steps; PPO and SAC methods). With
  /// `resume` it extends the run (InputError if below what is done). 0: the profile's, or on
  /// resume the run's own.
  long long total_steps = 0;
  /// > 0: iterations between checkpoints (and resume states) instead of the profile's. 0: the
  /// profile's, or on resume the run's own.
  int checkpoint_every = 0;
  /// > 0: keep a copy of the checkpoint, DIR/checkpoints/policy-<env steps>.ckpt, at the first
  /// iteration whose env steps reach each multiple of this (so a run's curve can be re-evaluated
  /// and its checkpoint chosen on the validation suite; docs/learning.md, "Kept checkpoints").
  /// 0: none. -1: kDefaultKeepEvery for a new run, or on resume the run's own.
  long long keep_every = -1;
};

/// The kept checkpoints' default interval in env steps: 0.25 M, so 0.25, 0.5, 1, 2 and 4 M are
/// among them.
constexpr long long kDefaultKeepEvery = 250'000;

/// The folder of a run's kept checkpoints (TrainOptions::keep_every): DIR/checkpoints.
std::filesystem::path kept_checkpoint_folder(const std::filesystem::path& run_folder);
/// A run's kept checkpoints, DIR/checkpoints/policy-<N>.ckpt, by their env steps N ascending
/// (files of other names are ignored; none if the folder does not exist).
std::vector<std::pair<long long, std::filesystem::path>> kept_checkpoints(const std::filesystem::path& run_folder);

/// Creates a training's output folder once its options are validated; throws InputError naming the
/// run it holds unless `options.overwrite` (offering --resume for a method that resumes).
void prepare_run_folder(const TrainOptions& options, const std::filesystem::path& out);

struct TrainResult {
  std::filesystem::path checkpoint;
  long long env_steps = 0;           ///< trained (the teacher buffer not included)
  long long teacher_buffer_steps = 0;
  double seconds = 0.0;              ///< whole run, wall-clock
  rl::IterationStats last;
};

/// --student-base: validates options.student_base for the method and, with "pid" (or a profile whose
/// inputs already say pid), makes `profile`'s student a residual policy: the inputs' student_base and
/// the student network's base_action_offset (a residual starts at std 0.37, as the teacher does).
/// Call after profile.env.inputs is final (a student takes its teacher's). InputError naming the value.
void apply_student_base(const TrainOptions& options, TrainProfile& profile);

}  // namespace offroad::learning
