// The two losses of the on-policy learners, each written to match its equations, with the hand
// derived backward pass into the actor-critic.
//
//   PPO (student minibatch):
//     ratio = exp(log pi(a|s) - log pi_old(a|s)),  A normalised per minibatch (optional)
//     L_clip = mean(max(-A ratio, -A clip(ratio, 1 - c, 1 + c)))
//     L_V = 0.5 mean((V - G)^2)   or, clipped, 0.5 mean(max((V - G)^2, (V_old + clip(V - V_old, -c_v, c_v) - G)^2))
//     loss = L_clip - ent_coef H + vf_coef L_V
//   TAD (teacher minibatch, docs/method.md, "Teacher minibatches: the TAD term"):
//     rho = exp(log pi(a|s_student) - log mu(a|s_teacher))
//     D = G - V(s_student)  with V detached;  D_hat = (D - mean(A_teacher)) / (std(D) + 1e-8)
//     L_TAD = -mean(max(0, D_hat min(rho, 1 + eps_T)));  loss = tad_coef L_TAD - teacher_ent_coef H
//   BC (BC, DAgger, PPO+BC): regression of the policy mean onto target (teacher) actions
//     L_BC = 0.5 mean_i |mu(s_i) - a_i|^2        (squared norm over the action dimensions)
//   Expectile (IQL's value loss), for residuals u_i:
//     L_tau = mean_i |tau - 1(u_i < 0)| u_i^2     (tau = 0.5: half the mean squared error)
#pragma once

#include "rl/actor_critic.h"
#include "rl/actor_critic_pass.h"
#include "rl/rollout.h"

namespace offroad::rl {

/// PPO's loss coefficients.
struct PpoLossConfig {
  double clip = 0.2;
  bool normalize_advantages = true;
  bool clip_value_loss = false;
  double value_clip = 0.2;
  double ent_coef = 0.0;
  double vf_coef = 0.5;
};

/// TADPO's teacher-minibatch coefficients (docs/method.md, "Hyperparameters"; the paper's text
/// reports eps_T 0.5 as best).
struct TadLossConfig {
  double tad_coef = 0.4;
  double teacher_ent_coef = 0.001;
  double eps_t = 0.2;
};

/// The parts of a minibatch loss and its diagnostics.
struct LossTerms {
  double total = 0.0;
  double policy_loss = 0.0;    ///< L_clip (PPO) or L_TAD (teacher)
  double value_loss = 0.0;     ///< L_V, unscaled (0 for teacher minibatches)
  double entropy = 0.0;
  double approx_kl = 0.0;      ///< mean((ratio - 1) - log ratio)
  double clip_fraction = 0.0;  ///< PPO: share with |ratio - 1| > clip; TAD: share with rho capped
  double active_fraction = 0.0;  ///< TAD: share of samples with D_hat > 0 and rho < 1 + eps_T
};

/// The PPO loss of a student minibatch; with `accumulate_gradients`, also adds its gradient into
/// the actor-critic's parameter gradients (which the caller zeroes).
LossTerms ppo_loss(ActorCritic& policy, const Minibatch& batch, const PpoLossConfig& config,
                   bool accumulate_gradients);
/// The same through `pass` (e.g. a ShardedPass over both cores): the loss, its normalisations and
/// its diagnostics are computed over the whole minibatch, only the networks' passes are split.
LossTerms ppo_loss(ActorCriticPass& pass, const Minibatch& batch, const PpoLossConfig& config,
                   bool accumulate_gradients);

/// The TAD loss of a teacher minibatch (batch.old_log_probs = log mu, batch.advantages = teacher
/// advantages, batch.returns = G). Only the policy (mean and log-std, through the encoder) gets
/// gradient; the critic's parameters receive none.
LossTerms tad_loss(ActorCritic& policy, const Minibatch& batch, const TadLossConfig& config,
                   bool accumulate_gradients);
/// The same through `pass` (D's standardisation over the whole minibatch).
LossTerms tad_loss(ActorCriticPass& pass, const Minibatch& batch, const TadLossConfig& config,
                   bool accumulate_gradients);

/// The BC loss of the policy mean on `observations` (vector part already normalised) against
/// `target_actions` (action_size x n). With `coef` != 0, adds coef * dL_BC into the actor's (and the
/// encoder's) parameter gradients; the critic and the log-std receive none. Returns L_BC.
double bc_loss(ActorCritic& policy, const ObservationBatch& observations, const nn::Matrix& target_actions,
               double coef);
/// The same through `pass`.
double bc_loss(ActorCriticPass& pass, const ObservationBatch& observations, const nn::Matrix& target_actions,
               double coef);

/// The expectile loss L_tau of residuals `u` (1 x n), tau in (0, 1). If `grad` is given, it
/// receives dL_tau/du (1 x n).
double expectile_loss(const nn::RowVector& u, double tau, nn::RowVector* grad = nullptr);

/// Sample mean and (n - 1)-denominator standard deviation, as torch.std; 0 for fewer than 2 values.
double row_mean(const nn::RowVector& x);
double row_std(const nn::RowVector& x);

}  // namespace offroad::rl
