// DAgger (Ross, Gordon & Bagnell 2011; docs/method.md, "DAgger"): the student learns from teacher
// labels on the states its own behaviour visits, iterated. Iteration i:
//   1. beta_i = beta0 * beta_decay^i;
//   2. roll out the mixture policy for steps_per_env steps of every env: at each step and in each
//      env, the teacher's action with probability beta_i (one seeded uniform draw), otherwise the
//      student's; both act deterministically (their means, clipped when sent);
//   3. label every visited state with the teacher's mean action, a*_t = mean_teacher(s_teacher,t):
//      the teacher reads the privileged part of the same state, the dataset keeps the student's
//      observation (vector, image);
//   4. aggregate: D <- D u {(s_student,t, a*_t)}, and merge the new observations into the
//      student's normaliser;
//   5. retrain the student on the whole of D: `epochs` passes of BC (bc.h) minimising
//      L_BC = 0.5 mean_{(s, a*) in D} |mu_theta(s) - a*|^2,
//      warm-started from the previous iteration's student rather than from scratch (the usual
//      practice; the aggregate, not the initialisation, carries DAgger's guarantee).
// With beta0 = 1 the first iteration is pure teacher data, i.e. BC on noise-free teacher labels.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>

#include "rl/actor_critic.h"
#include "nn/optim.h"
#include "rl/teacher_buffer.h"
#include "rl/training_log.h"
#include "rl/vec_env.h"

namespace offroad::rl {

/// Every DAgger hyperparameter.
struct DaggerConfig {
  int iterations = 10;
  int steps_per_env = 256;     ///< rollout length per env and iteration
  double beta0 = 1.0;          ///< the teacher's share in the first iteration's mixture
  double beta_decay = 0.5;     ///< beta_i = beta0 * beta_decay^i
  int epochs = 4;              ///< BC passes over the whole aggregate per iteration
  int minibatch_size = 256;
  double learning_rate = 3e-4;
  double max_grad_norm = 1.0;
  int stats_window = 100;      ///< episodes averaged for the logged return / success rate
  uint64_t seed = 0;
};
/// Throws InputError naming the field if a hyperparameter is out of range.
void validate(const DaggerConfig& config);
nlohmann::json to_json(const DaggerConfig& config);

class DaggerTrainer {
 public:
  /// `env` must provide the privileged part the teacher reads; `env`, `student` and `teacher`
  /// must outlive the trainer. The envs are reset here from the config's seed.
  DaggerTrainer(VecEnv& env, ActorCritic& student, TeacherPolicy& teacher, const DaggerConfig& config);

  /// One rollout, aggregation and retraining. The record: env_steps (= the aggregate's size),
  /// the mixture policy's episodes (return, length, success over the last stats_window),
  /// policy_loss = bc_loss = L_BC over the iteration's minibatches, teacher_minibatches (gradient
  /// steps), learning_rate, steps_per_second (rollout and retraining).
  IterationStats iterate();

  /// beta_i for iteration i (0-based).
  double beta(long long i) const;
  long long total_iterations() const { return config_.iterations; }
  long long iteration() const { return iteration_; }
  long long env_steps() const { return aggregate_.size(); }
  /// The share of the last rollout's actions that were the teacher's.
  double last_teacher_share() const { return last_teacher_share_; }
  /// The aggregate: raw student observations (no privileged part) and their teacher labels.
  const ObservationBatch& observations() const { return aggregate_; }
  const nn::Matrix& labels() const { return labels_; }
  const DaggerConfig& config() const { return config_; }

 private:
  VecEnv& env_;
  ActorCritic& student_;
  TeacherPolicy& teacher_;
  DaggerConfig config_;
  nn::Adam optimizer_;
  Rng mixture_rng_, minibatch_rng_;
  ObservationBatch observations_;
  ObservationBatch aggregate_;
  nn::Matrix labels_;
  RecentEpisodes recent_{config_.stats_window};
  long long iteration_ = 0, episodes_ = 0;
  double last_teacher_share_ = 0.0;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace offroad::rl
