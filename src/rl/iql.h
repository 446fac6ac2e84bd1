// Implicit Q-learning (Kostrikov, Nair & Levine 2021; docs/method.md, "IQL") on the teacher's data: an
// offline RL learner that never queries actions outside the dataset. On a minibatch of teacher
// transitions (s, a, r, d, s') (TeacherData; d = terminated, truncated episodes bootstrap from
// their final observation):
//
//   value:   L_V  = mean L_tau(min_k Qtarg_k(s, a) - V(s)),  L_tau(u) = |tau - 1(u < 0)| u^2
//            (expectile regression: with tau > 0.5, V tracks an upper expectile of Q over the
//            dataset's actions, i.e. the value of the better in-distribution actions)
//   Q:       L_Q  = 1/2 sum_k mean((Q_k(s, a) - y)^2),  y = r + gamma (1 - d) V(s')   (y a constant)
//   policy:  L_pi = -mean(w log pi(a | s_student)),  w = min(exp(beta (min_k Qtarg_k(s, a) - V(s))), w_max)
//            (advantage-weighted regression; w a constant)
//   target:  Qtarg_k <- (1 - polyak) Qtarg_k + polyak Q_k
// One gradient step = a V step, then the policy step and the Q step (both with the updated V),
// then the Polyak update: the order of the authors' implementation.
//
// Networks: the policy is the student ActorCritic (CNN encoder, actor MLP, state-independent
// log-std; its critic head is not used), pi(a | s) its Gaussian, evaluated at the teacher's stored
// (unclipped) action. The critics Q_1, Q_2 and V are MLPs on the *privileged* teacher observation
// (with its own normaliser fitted to the dataset) - an asymmetric actor-critic: the critics exist
// only during training, so they may see what the student cannot, which also spares three CNN
// encoders per step; the student still sees only its own observation. Q takes the action as the
// env executed it (clipped to [-1, 1]).
#pragma once

#include <chrono>
#include <cstdint>
#include <vector>

#include "rl/actor_critic.h"
#include "rl/actor_critic_pass.h"
#include "nn/layers.h"
#include "nn/normalizer.h"
#include "nn/optim.h"
#include "rl/teacher_buffer.h"
#include "rl/training_log.h"

namespace offroad::rl {

class TrainingState;

/// Every IQL hyperparameter (defaults: the paper's locomotion settings).
struct IqlConfig {
  int gradient_steps = 10'000;
  int steps_per_iteration = 250;   ///< gradient steps per logged iteration
  int minibatch_size = 256;
  double gamma = 0.99;
  double expectile = 0.7;          ///< tau
  double temperature = 3.0;        ///< beta
  double max_weight = 100.0;       ///< w_max
  double polyak = 0.005;
  double actor_learning_rate = 3e-4;
  double critic_learning_rate = 3e-4;
  std::vector<int> critic_hidden = {256, 256};
  nn::Activation critic_activation = nn::Activation::kRelu;
  uint64_t seed = 0;
};
/// Throws InputError naming the field if a hyperparameter is out of range.
void validate(const IqlConfig& config);
nlohmann::json to_json(const IqlConfig& config);

/// A minibatch of IQL transitions, as the networks take them.
struct IqlBatch {
  ObservationBatch student;   ///< the policy's input (vector normalised with the policy's statistics)
  nn::Matrix critic_input;    ///< normalised privileged observation s
  nn::Matrix next_critic_input;  ///< normalised privileged observation s' (meaningless where done)
  nn::Matrix actions;         ///< the teacher's sampled actions (for log pi)
  nn::Matrix executed;        ///< the same clipped to [-1, 1] (for Q)
  nn::RowVector rewards;
  nn::RowVector dones;        ///< 1 for terminated transitions
  int size() const { return static_cast<int>(actions.cols()); }
};

/// The losses of one gradient step (each before its own step).
struct IqlLosses {
  double value = 0.0;
  double q = 0.0;
  double policy = 0.0;
  double mean_weight = 0.0;  ///< mean w of the policy step
};

class IqlTrainer {
 public:
  /// `policy` and `data` must outlive the trainer. The data needs privileged observations and
  /// next states (fill_teacher_buffer records both); InputError otherwise or if its student
  /// observations do not match the policy. Fits both normalisers to the data.
  IqlTrainer(ActorCritic& policy, const TeacherData& data, const IqlConfig& config);

  /// steps_per_iteration gradient steps on freshly drawn minibatches. The record: env_steps (the
  /// dataset size), value_loss = L_V, q_loss = L_Q, policy_loss = L_pi (means over the steps),
  /// teacher_minibatches (gradient steps), learning_rate (the actor's), wall_time_s.
  IterationStats iterate();

  /// The transitions at `indices` (buffer samples).
  IqlBatch batch(const std::vector<int>& indices) const;
  /// One gradient step on `batch`: V, then policy and Q, then the targets.
  IqlLosses update(const IqlBatch& batch);

  /// Each loss on `batch`; with `accumulate`, also adds its gradient into its own network's
  /// parameters (V; Q_1 and Q_2; the policy), which the caller zeroes.
  double value_loss(const IqlBatch& batch, bool accumulate);
  double q_loss(const IqlBatch& batch, bool accumulate);
  /// The policy loss through the trainer's own 2-shard pass (as update() runs it).
  double policy_loss(const IqlBatch& batch, bool accumulate, double* mean_weight = nullptr);
  /// The same through `pass` over the trainer's policy (e.g. a SerialPass: the one-thread
  /// gradient the 2-shard one is checked against).
  double policy_loss(ActorCriticPass& pass, const IqlBatch& batch, bool accumulate, double* mean_weight = nullptr);

  nn::Sequential& value_network() { return value_; }
  nn::Sequential& q_network(int k) { return k == 0 ? q1_ : q2_; }
  const nn::Sequential& target_q_network(int k) const { return k == 0 ? q1_target_ : q2_target_; }
  long long total_iterations() const;
  long long iteration() const { return iteration_; }
  long long gradient_steps() const { return gradient_steps_; }
  const IqlConfig& config() const { return config_; }

  /// The trainer's part of a resume state (imitation_state.cc): the policy, V, Q_1, Q_2, their
  /// targets, the critics' normaliser, the three Adams, the minibatch stream and the counters; and
  /// back into a trainer built on the same (regenerated) teacher data, which is not stored.
  void save_state(TrainingState& state) const;
  void restore_state(const TrainingState& state);

 private:
  nn::Matrix q_input(const nn::Matrix& critic_input, const nn::Matrix& actions) const;
  nn::RowVector target_q(const IqlBatch& batch) const;

  ActorCritic& policy_;
  const TeacherData& data_;
  IqlConfig config_;
  nn::RunningNormalizer critic_normalizer_;
  nn::Sequential q1_, q2_, q1_target_, q2_target_, value_;
  nn::Adam policy_optimizer_, q_optimizer_, value_optimizer_;
  /// The policy's minibatch passes on kUpdateShards contiguous column shards (rl/actor_critic_pass.h;
  /// the critics are small MLPs and stay on the calling thread).
  ThreadPool pool_;
  ShardedPass pass_;
  Rng minibatch_rng_;
  long long iteration_ = 0, gradient_steps_ = 0;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace offroad::rl
