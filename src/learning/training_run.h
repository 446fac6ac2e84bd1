// The steps every training recipe shares, written once. A TrainingRun is a recipe's run with its
// preamble done - the options checked against the method, the frozen teacher loaded (methods that
// learn from it) and its observation config taken, the run folder prepared, the training routes
// built, the env threads started - and it gives the recipe the rest: the envs, the teacher buffer,
// the logged training loop, policy.ckpt, the resume state and run.json. The recipes themselves (one
// train_<recipe>.cc each) are declared at the end; training_pipeline.cc's table lists them.
//
// A resumed run (TrainOptions::resume) takes its options from its resume state
// (DIR/resume/state.ckpt), checks that the method, the profile and the teacher are the ones it was
// started with, and the recipe then builds its learner as for a new run (the teacher buffer is
// refilled deterministically) before loop() puts the learner back at the checkpoint through its
// Resumable.
#pragma once

#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "core/thread_pool.h"
#include "learning/driving_env.h"
#include "learning/policy_checkpoint.h"
#include "learning/training_options.h"
#include "rl/policy.h"
#include "rl/teacher_buffer.h"
#include "rl/training_log.h"
#include "rl/training_state.h"
#include "rl/vec_env.h"

namespace offroad::learning {

struct TrainingMethod;

/// Where a run folder keeps its resume state: DIR/resume/state.ckpt.
std::filesystem::path resume_state_file(const std::filesystem::path& run_folder);

class TrainingRun {
 public:
  /// The preamble: --teacher-base checked and applied (teacher only), the teacher loaded and its
  /// observation config taken (methods that learn from it; InputError naming the file if unusable),
  /// the --student-* options applied (apply_student_base), the run folder prepared, the routes
  /// built; then one progress line names the run. Nothing is written before every option is checked.
  TrainingRun(const TrainOptions& options, const TrainingMethod& method, std::ostream* progress);

  const TrainOptions& options() const { return options_; }
  const TrainingMethod& method() const { return method_; }
  const std::string& name() const;
  /// The profile, final once the recipe has set what is its own (e.g. the teacher's residual form).
  TrainProfile& profile() { return profile_; }
  const std::filesystem::path& out() const { return out_; }
  /// The learner's seed: derive_seed(--seed, {"train", method}).
  uint64_t seed() const { return seed_; }
  /// derive_seed(seed(), {purpose}): the streams a recipe draws ("network", "teacher-buffer", ...).
  uint64_t seed_for(const char* purpose) const;

  /// Methods that learn from the teacher: its actor-critic (null otherwise).
  const rl::ActorCritic* teacher() const;

  /// profile().num_envs driving envs on the run's routes and threads, with the profile's env
  /// config observing `observation` (and the privileged part for a teacher with
  /// `privileged_teacher`).
  std::unique_ptr<rl::ThreadedVecEnv> envs(DrivingObservationKind observation, bool privileged_teacher);

  /// The teacher buffer every teacher-guided method starts from: the frozen teacher drives on its
  /// privileged inputs for `steps_per_env` steps per env while the student observations are
  /// recorded (seed_for("teacher-buffer")); one progress line ("teacher buffer: N steps in S s
  /// ..."). Counted as the result's teacher_buffer_steps.
  rl::TeacherData fill_teacher_buffer(int steps_per_env, double gamma, double lambda);

  /// What a learner gives loop() to make its run resumable: its state into the resume state, and
  /// back (called once, before the first iteration of a resumed run).
  struct Resumable {
    std::function<void(rl::TrainingState&)> save;
    std::function<void(const rl::TrainingState&)> restore;
  };

  /// `total` iterations of `iterate`, each appended to training.csv and reported with
  /// `line(stats, i)`; after the first iteration past each multiple of options().keep_every env
  /// steps, `save()` and a kept copy of policy.ckpt (DIR/checkpoints/policy-<steps>.ckpt); after
  /// every profile().checkpoint_every-th iteration and the last, `save()`,
  /// the resume state (with `resumable`: DIR/resume/state.ckpt, atomically) and the learning curve
  /// (`title`, plotted against `axis`). A resumed run first restores the learner, rewrites
  /// training.csv with the checkpointed iterations and continues from there. Returns the last
  /// iteration's stats.
  rl::IterationStats loop(long long total, const std::function<rl::IterationStats()>& iterate,
                          const std::function<std::string(const rl::IterationStats&, long long i)>& line,
                          const std::function<void()>& save, const std::string& title,
                          rl::CurveAxis axis = rl::CurveAxis::env_steps, const Resumable* resumable = nullptr);
  /// loop() for a learner that acts as it learns (PPO, SAC): rl::progress_line over its
  /// `total_steps` env steps, the curve "<method> (seed S)" against env steps.
  rl::IterationStats loop(long long total, long long total_steps, const std::function<rl::IterationStats()>& iterate,
                          const std::function<void()>& save, const Resumable* resumable = nullptr);

  /// The resume state this run continues, or null for a new run.
  const rl::TrainingState* resumed() const { return resumed_ ? &*resumed_ : nullptr; }

  /// Writes `policy` as the run's policy.ckpt (atomically): the method, the seed, `steps` and
  /// `extra` (with the profile's name) as metadata, and `training_state` - modules that do not act
  /// but continue the training (SAC's critics) - beside it.
  void save_policy(const rl::Policy& policy, PolicyRole role, long long steps, nlohmann::json extra,
                   const std::vector<std::pair<std::string, const nn::Module*>>& training_state = {}) const;

  /// What run.json will hold beside the fields finish() writes; a recipe adds its own.
  nlohmann::json& record() { return record_; }
  /// Completes `result` (checkpoint, teacher buffer steps, seconds) and the record (the method,
  /// seed, final profile, teacher checkpoint, env and teacher-buffer steps, wall time, final return
  /// and success rate), writes run.json and says what was written.
  TrainResult finish(TrainResult result);

  void say(const std::string& line) const;

 private:
  /// Checks a resume state against the method and takes the run's options from it.
  void adopt_resume_state();
  /// Checks the resumed run's teacher and profile against this build's (InputError naming the state).
  void check_resumed_run() const;
  /// The method's total_steps in profile_ (null for methods whose length is no env-step count).
  long long* run_length();
  /// Sets the method's run length (its total_steps) from --total-steps or the resumed run's own,
  /// refusing a length below what is done.
  void apply_total_steps();
  /// The run's options and the profile as the resume state records them.
  nlohmann::json run_values() const;
  /// Copies policy.ckpt to DIR/checkpoints/policy-<env_steps>.ckpt (TrainOptions::keep_every).
  void keep_checkpoint(long long env_steps) const;
  /// Writes DIR/resume/state.ckpt: the run's values (with `total`, the iterations planned), the log
  /// so far and the learner's state.
  void save_resume_state(const std::vector<rl::IterationStats>& history, long long total, const Resumable& resumable);

  TrainOptions options_;
  const TrainingMethod& method_;
  std::ostream* progress_;
  std::chrono::steady_clock::time_point start_;
  TrainProfile profile_;
  std::filesystem::path out_;
  uint64_t seed_ = 0;
  std::optional<DrivingPolicy> teacher_;
  std::filesystem::path teacher_file_;
  std::shared_ptr<const std::vector<DrivingRoute>> routes_;
  std::unique_ptr<ThreadPool> pool_;
  long long teacher_buffer_steps_ = 0;
  nlohmann::json record_ = nlohmann::json::object();
  std::optional<rl::TrainingState> resumed_;
  long long total_steps_ = 0;        ///< the run's length in env steps (0: not counted in env steps)
  nlohmann::json profile_at_start_;  ///< to_json(profile_) once the preamble set it
  std::string teacher_hash_;       ///< of the teacher checkpoint's bytes, checked on resume
  nlohmann::json segments_ = nlohmann::json::array();  ///< the run's segments, this one last
};

// ---- the recipes --------------------------------------------------------------------------------
// Each trains its method on a TrainingRun and returns run.finish(...). A new learned method is a
// train_<method>.cc defining its recipe, its declaration here and its row in training_pipeline.cc.

// train_ppo.cc: PPO on one observation, alone or with the teacher buffer's terms
TrainResult train_teacher(TrainingRun& run);   ///< PPO on the privileged observation
TrainResult train_ppo(TrainingRun& run);       ///< PPO on the student observation
TrainResult train_tadpo(TrainingRun& run);     ///< PPO + TAD minibatches on the teacher buffer
TrainResult train_ppo_bc(TrainingRun& run);    ///< PPO + a BC term on the teacher buffer
// train_imitation.cc: learning from the teacher's labels without PPO
TrainResult train_bc(TrainingRun& run);
TrainResult train_dagger(TrainingRun& run);
TrainResult train_iql(TrainingRun& run);
// train_sac.cc
TrainResult train_sac(TrainingRun& run);
TrainResult train_sac_teacher(TrainingRun& run);  ///< SAC with the teacher's frozen transitions
// train_gps.cc
TrainResult train_gps(TrainingRun& run);  ///< guided policy search: MPPI on the privileged state guides the student

// train_tdmpc.cc
TrainResult train_tdmpc(TrainingRun& run);  ///< TD-MPC on the student observation

}  // namespace offroad::learning
