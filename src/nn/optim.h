// Optimisation: Adam, global gradient-norm clipping, and weight copying / Polyak averaging for
// target networks.
#pragma once

#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "nn/module.h"

namespace offroad::nn {

/// The parameters of several modules in one list, names prefixed "<module name>." (e.g. an actor,
/// a critic and a DiagonalGaussian optimised together).
std::vector<NamedParameter> collect_parameters(std::initializer_list<std::pair<std::string, Module*>> modules);

struct AdamConfig {
  double learning_rate = 3e-4;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double epsilon = 1e-8;
};

/// Adam (Kingma & Ba) with bias correction, over a fixed list of parameters. The first and second
/// moments are kept in double so that long runs do not drift from float rounding.
class Adam {
 public:
  /// Throws InputError if a hyperparameter is out of range (naming it).
  Adam(std::vector<NamedParameter> parameters, const AdamConfig& config = {});
  /// One update from the accumulated gradients (it does not zero them).
  void step();
  void zero_grad();
  void set_learning_rate(double learning_rate);
  const AdamConfig& config() const { return config_; }
  /// Steps taken so far.
  long steps() const { return steps_; }
  const std::vector<NamedParameter>& parameters() const { return parameters_; }
  /// The moments, one per parameter in parameters() order (what a resume state stores).
  const std::vector<Eigen::MatrixXd>& first_moments() const { return first_moment_; }
  const std::vector<Eigen::MatrixXd>& second_moments() const { return second_moment_; }
  /// Replaces the moments and the step count with saved ones, so the next step() is the one the
  /// saving optimiser would have taken. InputError (naming `source` and the parameter) if their
  /// number or shapes differ from the parameters'.
  void restore(std::vector<Eigen::MatrixXd> first, std::vector<Eigen::MatrixXd> second, long steps,
               const std::string& source);

 private:
  std::vector<NamedParameter> parameters_;
  AdamConfig config_;
  std::vector<Eigen::MatrixXd> first_moment_, second_moment_;
  long steps_ = 0;
};

/// sqrt of the sum of all squared gradient entries.
double global_grad_norm(const std::vector<NamedParameter>& parameters);
/// Scales all gradients by max_norm / norm when the global norm exceeds max_norm, so it becomes
/// exactly max_norm (up to float rounding). Returns the norm before clipping.
double clip_grad_norm(const std::vector<NamedParameter>& parameters, double max_norm);

/// to = from, parameter by parameter. The modules must have the same parameter names and shapes
/// (OFFROAD_CHECK: a mismatch is a bug in the caller).
void copy_parameters(const Module& from, Module& to);
/// to = (1 - tau) * to + tau * from (Polyak averaging of a target network).
void polyak_update(const Module& from, Module& to, double tau);

}  // namespace offroad::nn
