// PPO (CleanRL / SB3 semantics) and TADPO in one trainer: an iteration collects an on-policy
// rollout of the student on a VecEnv, computes GAE with the student's critic, then runs n_epochs of
// minibatch updates. Without teacher data every minibatch is a PPO minibatch; with teacher data
// (set_teacher_data) the minibatches follow tadpo_schedule() and teacher minibatches use the TAD
// loss (losses.h). One Adam step with global grad-norm clipping per minibatch.
//
// PPO+BC (set_bc_data; docs/method.md, "PPO+BC"): every student minibatch's loss gets a behaviour-
// cloning term on a minibatch of the teacher buffer (the same buffer TADPO uses: student
// observations, the teacher's actions), so the only difference from TADPO is the teacher loss:
//   loss = L_PPO(student minibatch) + bc_coef L_BC(teacher minibatch),  L_BC = 0.5 mean |mu(s) - a|^2
// The teacher minibatches cycle through a fresh shuffle of the buffer whenever it is used up.
#pragma once

#include <chrono>
#include <deque>
#include <optional>
#include <ostream>

#include "rl/actor_critic.h"
#include "rl/losses.h"
#include "nn/optim.h"
#include "rl/rollout.h"
#include "rl/teacher_buffer.h"
#include "rl/training_log.h"
#include "rl/training_state.h"
#include "rl/vec_env.h"

namespace offroad::rl {

/// Every PPO hyperparameter (the defaults, and where they differ from SB3's: docs/method.md,
/// "Hyperparameters").
struct PpoConfig {
  long long total_steps = 1'000'000;  ///< environment steps (sets the number of iterations)
  int steps_per_env = 128;            ///< rollout length per env per iteration
  int epochs = 10;
  int minibatch_size = 256;
  double learning_rate = 3e-4;
  bool anneal_learning_rate = true;   ///< linear decay to 0 over the iterations
  double gamma = 0.99;
  double gae_lambda = 0.95;
  PpoLossConfig loss;
  double max_grad_norm = 0.5;
  double target_kl = 0.0;             ///< > 0: stop the update when a minibatch's approx-KL exceeds it
  int stats_window = 100;             ///< episodes averaged for the logged return / success rate
  uint64_t seed = 0;
};
/// Throws InputError naming the field if a hyperparameter is out of range.
void validate(const PpoConfig& config);
nlohmann::json to_json(const PpoConfig& config);

/// TADPO's own hyperparameters (docs/method.md, "Hyperparameters").
struct TadpoConfig {
  TadLossConfig loss;
  double teacher_probability = 0.5;  ///< p
  int teacher_steps_per_env = 1024;  ///< the teacher buffer holds this x num_envs transitions
};
nlohmann::json to_json(const TadpoConfig& config);

/// PPO+BC's own hyperparameters.
struct PpoBcConfig {
  double bc_coef = 0.5;              ///< weight of L_BC against the PPO loss
  int teacher_steps_per_env = 1024;  ///< the teacher buffer holds this x num_envs transitions
};
nlohmann::json to_json(const PpoBcConfig& config);

class PpoTrainer {
 public:
  /// `env` and `policy` must outlive the trainer; the envs are reset here from the config's seed.
  PpoTrainer(VecEnv& env, ActorCritic& policy, const PpoConfig& config);

  /// Makes the update TADPO's. The teacher buffer's layout must match the env's.
  void set_teacher_data(TeacherData data, const TadpoConfig& config);
  bool has_teacher() const { return teacher_.has_value(); }
  /// Makes the update PPO+BC's (exclusive with set_teacher_data). The teacher buffer's layout must
  /// match the env's.
  void set_bc_data(TeacherData data, const PpoBcConfig& config);

  /// One rollout and one update.
  IterationStats iterate();
  /// Iterates until total_steps, appending each iteration to `log` and printing progress_line()
  /// to `progress` (either may be null).
  void train(TrainingLog* log, std::ostream* progress);

  /// Sets the run's length (config().total_steps and the iteration count from it): a resumed run
  /// extended with --total-steps. The learning-rate anneal then runs from the current iteration's
  /// rate toward 0 at the new last iteration (lr * (1 - i / total_iterations()) from i on).
  void set_total_steps(long long total_steps);

  /// Everything that continues the training exactly, into a resume state (trainer_state.cc): the
  /// policy and its normaliser, Adam's moments, the random streams, the counters, the episode
  /// window, PPO+BC's minibatch cycle and the envs' replay records with a hash of each current
  /// observation. The teacher data is not stored: the run refills it deterministically.
  void save_state(TrainingState& state) const;
  /// Puts the trainer (and its envs, by replay) back where save_state() was; set_teacher_data /
  /// set_bc_data first. InputError naming the state's file if it does not fit the trainer or a
  /// replayed observation differs from the saved one.
  void restore_state(const TrainingState& state);

  long long total_iterations() const { return total_iterations_; }
  long long iteration() const { return iteration_; }
  long long env_steps() const { return env_steps_; }
  const RolloutBuffer& rollout() const { return buffer_; }
  const PpoConfig& config() const { return config_; }

 private:
  void collect_rollout(IterationStats& stats);
  void update(IterationStats& stats);
  nn::RowVector values_of(const ObservationBatch& raw) const;

  VecEnv& env_;
  ActorCritic& policy_;
  PpoConfig config_;
  nn::Adam optimizer_;
  RolloutBuffer buffer_;
  ObservationBatch observations_;
  Rng action_rng_, minibatch_rng_, schedule_rng_;
  std::optional<TeacherData> teacher_;
  TadpoConfig tadpo_;
  std::optional<TeacherData> bc_data_;
  PpoBcConfig ppo_bc_;
  std::vector<std::vector<int>> bc_batches_;
  size_t next_bc_batch_ = 0;
  RecentEpisodes recent_{config_.stats_window};
  long long total_iterations_ = 0, iteration_ = 0, env_steps_ = 0, episodes_ = 0;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace offroad::rl
