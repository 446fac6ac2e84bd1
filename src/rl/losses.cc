#include "rl/losses.h"

#include <algorithm>
#include <cmath>

#include "offroad/error.h"

namespace offroad::rl {

double row_mean(const nn::RowVector& x) { return x.size() ? x.cast<double>().mean() : 0.0; }

double row_std(const nn::RowVector& x) {
  const Eigen::Index n = x.size();
  if (n < 2) return 0.0;
  const double mean = row_mean(x);
  return std::sqrt((x.cast<double>().array() - mean).square().sum() / double(n - 1));
}

namespace {

// Every per-sample quantity below is 1 x n; a mismatch would silently broadcast in NumPy-style code,
// so the shapes are asserted once, here.
void check_batch(const ActorCritic& policy, const Minibatch& batch) {
  const Eigen::Index n = batch.actions.cols();
  OFFROAD_CHECK(n > 0, "empty minibatch");
  OFFROAD_CHECK(batch.actions.rows() == policy.action_size(), "actions have the wrong number of rows");
  OFFROAD_CHECK(batch.observations.vector.cols() == n && batch.old_log_probs.cols() == n &&
                    batch.old_values.cols() == n && batch.advantages.cols() == n && batch.returns.cols() == n,
                "minibatch fields must all be 1 x n");
}

}  // namespace

LossTerms ppo_loss(ActorCritic& policy, const Minibatch& batch, const PpoLossConfig& config,
                   bool accumulate_gradients) {
  SerialPass pass(policy);
  return ppo_loss(pass, batch, config, accumulate_gradients);
}

LossTerms ppo_loss(ActorCriticPass& pass, const Minibatch& batch, const PpoLossConfig& config,
                   bool accumulate_gradients) {
  ActorCritic& policy = pass.policy();
  check_batch(policy, batch);
  const int n = batch.size();
  const ActorCriticOutput out = pass.forward(batch.observations.vector, batch.observations.image, accumulate_gradients);
  const nn::RowVector log_prob = policy.distribution().log_prob(out.mean, batch.actions);
  OFFROAD_CHECK(log_prob.cols() == n && out.value.cols() == n, "network outputs must be 1 x n");

  const double adv_mean = config.normalize_advantages ? row_mean(batch.advantages) : 0.0;
  const double adv_scale = config.normalize_advantages ? 1.0 / (row_std(batch.advantages) + 1e-8) : 1.0;

  LossTerms terms;
  nn::RowVector grad_log_prob(n), grad_value(n);
  double value_loss_sum = 0.0;
  for (int i = 0; i < n; ++i) {
    const double advantage = (batch.advantages(i) - adv_mean) * adv_scale;
    const double log_ratio = double(log_prob(i)) - batch.old_log_probs(i);
    const double ratio = std::exp(log_ratio);
    const double unclipped = -advantage * ratio;
    const double clipped = -advantage * std::clamp(ratio, 1.0 - config.clip, 1.0 + config.clip);
    terms.policy_loss += std::max(unclipped, clipped);
    // The clipped branch is strictly larger only when the ratio is clamped: then it is constant.
    grad_log_prob(i) = static_cast<float>(unclipped >= clipped ? -advantage * ratio / n : 0.0);
    terms.approx_kl += (ratio - 1.0) - log_ratio;
    terms.clip_fraction += std::abs(ratio - 1.0) > config.clip ? 1.0 : 0.0;

    const double value = out.value(i), target = batch.returns(i);
    double loss_i = (value - target) * (value - target);
    double dloss_dvalue = value - target;
    if (config.clip_value_loss) {
      const double delta = value - batch.old_values(i);
      const double value_clipped = batch.old_values(i) + std::clamp(delta, -config.value_clip, config.value_clip);
      const double clipped_loss = (value_clipped - target) * (value_clipped - target);
      if (clipped_loss > loss_i) {
        loss_i = clipped_loss;
        dloss_dvalue = std::abs(delta) < config.value_clip ? value_clipped - target : 0.0;
      }
    }
    value_loss_sum += loss_i;
    // d(vf_coef * 0.5 * mean(loss_i)) / dvalue_i
    grad_value(i) = static_cast<float>(config.vf_coef * dloss_dvalue / n);
  }
  terms.policy_loss /= n;
  terms.value_loss = 0.5 * value_loss_sum / n;
  terms.approx_kl /= n;
  terms.clip_fraction /= n;
  terms.entropy = policy.distribution().entropy();
  terms.total = terms.policy_loss - config.ent_coef * terms.entropy + config.vf_coef * terms.value_loss;

  if (accumulate_gradients) {
    const nn::Matrix grad_mean = policy.distribution().log_prob_backward(out.mean, batch.actions, grad_log_prob);
    policy.distribution().entropy_backward(-config.ent_coef);
    pass.backward(grad_mean, &grad_value);
  }
  return terms;
}

LossTerms tad_loss(ActorCritic& policy, const Minibatch& batch, const TadLossConfig& config,
                   bool accumulate_gradients) {
  SerialPass pass(policy);
  return tad_loss(pass, batch, config, accumulate_gradients);
}

LossTerms tad_loss(ActorCriticPass& pass, const Minibatch& batch, const TadLossConfig& config,
                   bool accumulate_gradients) {
  ActorCritic& policy = pass.policy();
  check_batch(policy, batch);
  const int n = batch.size();
  const ActorCriticOutput out = pass.forward(batch.observations.vector, batch.observations.image, accumulate_gradients);
  const nn::RowVector log_prob = policy.distribution().log_prob(out.mean, batch.actions);
  OFFROAD_CHECK(log_prob.cols() == n && out.value.cols() == n, "network outputs must be 1 x n");

  // D uses the student's value as a constant: the backward pass below never reaches the critic.
  const nn::RowVector d = batch.returns - out.value;
  OFFROAD_CHECK(d.rows() == 1 && d.cols() == n, "D must be 1 x n");
  const double teacher_advantage_mean = row_mean(batch.advantages);
  const double d_scale = 1.0 / (row_std(d) + 1e-8);
  const double rho_cap = 1.0 + config.eps_t;

  LossTerms terms;
  nn::RowVector grad_log_prob(n);
  double sum = 0.0;
  for (int i = 0; i < n; ++i) {
    const double d_hat = (double(d(i)) - teacher_advantage_mean) * d_scale;
    const double log_rho = double(log_prob(i)) - batch.old_log_probs(i);
    const double rho = std::exp(log_rho);
    sum += std::max(0.0, d_hat * std::min(rho, rho_cap));
    const bool active = d_hat > 0.0 && rho < rho_cap;
    // d(tad_coef * -(1/n) d_hat rho) / dlog pi = -tad_coef d_hat rho / n while active, else 0.
    grad_log_prob(i) = static_cast<float>(active ? -config.tad_coef * d_hat * rho / n : 0.0);
    terms.active_fraction += active ? 1.0 : 0.0;
    terms.clip_fraction += rho >= rho_cap ? 1.0 : 0.0;
    terms.approx_kl += (rho - 1.0) - log_rho;
  }
  terms.policy_loss = -sum / n;
  terms.active_fraction /= n;
  terms.clip_fraction /= n;
  terms.approx_kl /= n;
  terms.entropy = policy.distribution().entropy();
  terms.total = config.tad_coef * terms.policy_loss - config.teacher_ent_coef * terms.entropy;

  if (accumulate_gradients) {
    const nn::Matrix grad_mean = policy.distribution().log_prob_backward(out.mean, batch.actions, grad_log_prob);
    policy.distribution().entropy_backward(-config.teacher_ent_coef);
    pass.backward(grad_mean, nullptr);
  }
  return terms;
}

double bc_loss(ActorCritic& policy, const ObservationBatch& observations, const nn::Matrix& target_actions,
               double coef) {
  SerialPass pass(policy);
  return bc_loss(pass, observations, target_actions, coef);
}

double bc_loss(ActorCriticPass& pass, const ObservationBatch& observations, const nn::Matrix& target_actions,
               double coef) {
  const Eigen::Index n = target_actions.cols();
  OFFROAD_CHECK(n > 0 && observations.vector.cols() == n, "bc: observations and targets must have n columns");
  OFFROAD_CHECK(target_actions.rows() == pass.policy().action_size(), "bc: targets have the wrong number of rows");
  const bool backward = coef != 0.0;
  const nn::Matrix mean = pass.forward(observations.vector, observations.image, backward, false).mean;
  const nn::Matrix residual = mean - target_actions;
  const double loss = 0.5 * residual.cast<double>().squaredNorm() / double(n);
  // dL/dmu = (mu - a) / n
  if (backward) pass.backward(residual * static_cast<float>(coef / double(n)), nullptr);
  return loss;
}

double expectile_loss(const nn::RowVector& u, double tau, nn::RowVector* grad) {
  OFFROAD_CHECK(tau > 0.0 && tau < 1.0, "expectile tau must be in (0, 1)");
  const Eigen::Index n = u.cols();
  OFFROAD_CHECK(n > 0, "expectile loss of no residuals");
  if (grad) grad->resize(n);
  double sum = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double r = u(i);
    const double weight = r < 0.0 ? 1.0 - tau : tau;
    sum += weight * r * r;
    if (grad) (*grad)(i) = static_cast<float>(2.0 * weight * r / double(n));
  }
  return sum / double(n);
}

}  // namespace offroad::rl
