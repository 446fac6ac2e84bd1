// Action distributions for the policy heads: a diagonal Gaussian with a state-independent log-std
// (PPO, TADPO, BC) and a tanh-squashed Gaussian (SAC, IQL). Batches are one sample per column.
// Each log-probability and entropy comes with its backward pass, so a loss written on them can be
// differentiated by hand back into the network that produced the mean.
#pragma once

#include "core/random.h"
#include "nn/module.h"

namespace offroad::nn {

/// N(mean, diag(exp(log_std))^2) with a learned log-std vector shared by all states. The mean comes
/// from a network; this module owns only the log-std parameter (named "log_std", size x 1).
class DiagonalGaussian : public Module {
 public:
  explicit DiagonalGaussian(int action_size, double initial_log_std = 0.0);
  int action_size() const { return static_cast<int>(log_std_.value.rows()); }
  const Parameter& log_std() const { return log_std_; }
  Parameter& log_std() { return log_std_; }

  /// mean + std * noise, noise drawn from `rng` in column order (same seed -> same actions).
  Matrix sample(const Matrix& mean, Rng& rng) const;
  /// log N(actions | mean, std) summed over action dimensions: 1 x batch.
  RowVector log_prob(const Matrix& mean, const Matrix& actions) const;
  /// Entropy of the distribution (the same for every state).
  double entropy() const;

  /// For a loss L with dL/dlog_prob = `grad_log_prob` (1 x batch): adds dL/dlog_std into the
  /// parameter's gradient and returns dL/dmean (size x batch).
  Matrix log_prob_backward(const Matrix& mean, const Matrix& actions, const RowVector& grad_log_prob);
  /// For a loss with dL/dentropy = `grad_entropy`: adds dL/dlog_std into the parameter's gradient.
  void entropy_backward(double grad_entropy);

  nlohmann::json describe() const override;
  void visit_parameters(const std::string& prefix,
                        const std::function<void(const std::string&, Parameter&)>& visit) override;

 private:
  Parameter log_std_;
};

/// A sample of the tanh-squashed Gaussian, with what its backward pass needs.
struct TanhGaussianSample {
  Matrix noise;      ///< the standard-normal draw
  Matrix pre_tanh;   ///< u = mean + exp(log_std) * noise
  Matrix action;     ///< tanh(u), in (-1, 1)
  RowVector log_prob;  ///< log density of the action, with the tanh change-of-variables correction
};

/// a = tanh(u), u ~ N(mean, diag(exp(log_std))^2), with state-dependent mean and log-std (both
/// size x batch, typically two outputs of the actor). log_std is used as given: SAC actors usually
/// clamp it (e.g. to [-20, 2]) before calling these.
namespace tanh_gaussian {

/// A reparameterised sample with noise drawn from `rng` in column order.
TanhGaussianSample sample(const Matrix& mean, const Matrix& log_std, Rng& rng);
/// The same with the noise given (size x batch).
TanhGaussianSample reparameterize(const Matrix& mean, const Matrix& log_std, const Matrix& noise);
/// For a loss L(action, log_prob) of a sample (e.g. SAC's alpha * log_prob - Q(s, action)), given
/// dL/daction and dL/dlog_prob, the gradients with respect to mean and log_std through the
/// reparameterisation (noise held fixed).
void sample_backward(const Matrix& log_std, const TanhGaussianSample& sample, const Matrix& grad_action,
                     const RowVector& grad_log_prob, Matrix* grad_mean, Matrix* grad_log_std);

/// log density of given actions (e.g. dataset actions for IQL); actions are clamped to
/// +-(1 - 1e-6) so that atanh stays finite.
RowVector log_prob(const Matrix& mean, const Matrix& log_std, const Matrix& action);
/// Gradients of L with dL/dlog_prob = `grad_log_prob` with respect to mean and log_std, actions fixed.
void log_prob_backward(const Matrix& mean, const Matrix& log_std, const Matrix& action,
                       const RowVector& grad_log_prob, Matrix* grad_mean, Matrix* grad_log_std);

/// tanh(mean): the deterministic action used at evaluation.
Matrix deterministic_action(const Matrix& mean);

}  // namespace tanh_gaussian

}  // namespace offroad::nn
