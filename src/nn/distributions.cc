#include "nn/distributions.h"

#include <algorithm>
#include <cmath>

#include "offroad/error.h"

namespace offroad::nn {

namespace {

constexpr double kHalfLog2Pi = 0.91893853320467274178;  // 0.5 * log(2 pi)

void check_same_shape(const Matrix& a, const Matrix& b, const char* what) {
  OFFROAD_CHECK(a.rows() == b.rows() && a.cols() == b.cols(),
                std::string(what) + ": shapes " + std::to_string(a.rows()) + "x" + std::to_string(a.cols()) +
                    " and " + std::to_string(b.rows()) + "x" + std::to_string(b.cols()) + " differ");
}

// log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u)), which stays finite for large |u|.
double log_one_minus_tanh_squared(double u) {
  const double z = -2.0 * u;
  const double softplus = std::max(z, 0.0) + std::log1p(std::exp(-std::abs(z)));
  return 2.0 * (std::log(2.0) - u - softplus);
}

}  // namespace

// ---- DiagonalGaussian ------------------------------------------------------------------------

DiagonalGaussian::DiagonalGaussian(int action_size, double initial_log_std) {
  OFFROAD_CHECK(action_size > 0, "action size must be positive");
  log_std_.reset(action_size, 1);
  log_std_.value.setConstant(static_cast<float>(initial_log_std));
}

Matrix DiagonalGaussian::sample(const Matrix& mean, Rng& rng) const {
  OFFROAD_CHECK(mean.rows() == action_size(), "mean has the wrong number of rows");
  Matrix out(mean.rows(), mean.cols());
  for (Eigen::Index n = 0; n < mean.cols(); ++n)
    for (Eigen::Index i = 0; i < mean.rows(); ++i)
      out(i, n) = static_cast<float>(mean(i, n) + std::exp(double(log_std_.value(i))) * rng.normal());
  return out;
}

RowVector DiagonalGaussian::log_prob(const Matrix& mean, const Matrix& actions) const {
  check_same_shape(mean, actions, "DiagonalGaussian::log_prob");
  OFFROAD_CHECK(mean.rows() == action_size(), "mean has the wrong number of rows");
  RowVector out(mean.cols());
  for (Eigen::Index n = 0; n < mean.cols(); ++n) {
    double sum = 0.0;
    for (Eigen::Index i = 0; i < mean.rows(); ++i) {
      const double log_std = log_std_.value(i);
      const double z = (double(actions(i, n)) - mean(i, n)) * std::exp(-log_std);
      sum += -0.5 * z * z - log_std - kHalfLog2Pi;
    }
    out(n) = static_cast<float>(sum);
  }
  return out;
}

double DiagonalGaussian::entropy() const {
  double sum = 0.0;
  for (Eigen::Index i = 0; i < log_std_.value.rows(); ++i) sum += log_std_.value(i) + 0.5 + kHalfLog2Pi;
  return sum;
}

Matrix DiagonalGaussian::log_prob_backward(const Matrix& mean, const Matrix& actions,
                                           const RowVector& grad_log_prob) {
  check_same_shape(mean, actions, "DiagonalGaussian::log_prob_backward");
  OFFROAD_CHECK(grad_log_prob.cols() == mean.cols(), "one log-prob gradient per sample expected");
  Matrix grad_mean(mean.rows(), mean.cols());
  for (Eigen::Index i = 0; i < mean.rows(); ++i) {
    const double inv_std = std::exp(-double(log_std_.value(i)));
    double grad_log_std = 0.0;
    for (Eigen::Index n = 0; n < mean.cols(); ++n) {
      const double z = (double(actions(i, n)) - mean(i, n)) * inv_std;
      // d/dmean = z / std; d/dlog_std = z^2 - 1.
      grad_mean(i, n) = static_cast<float>(grad_log_prob(n) * z * inv_std);
      grad_log_std += grad_log_prob(n) * (z * z - 1.0);
    }
    log_std_.grad(i) += static_cast<float>(grad_log_std);
  }
  return grad_mean;
}

void DiagonalGaussian::entropy_backward(double grad_entropy) {
  log_std_.grad.array() += static_cast<float>(grad_entropy);
}

nlohmann::json DiagonalGaussian::describe() const {
  return {{"type", "diagonal_gaussian"}, {"size", action_size()}};
}

void DiagonalGaussian::visit_parameters(const std::string& prefix,
                                        const std::function<void(const std::string&, Parameter&)>& visit) {
  visit(prefix + "log_std", log_std_);
}

// ---- TanhGaussian ----------------------------------------------------------------------------

namespace tanh_gaussian {

TanhGaussianSample sample(const Matrix& mean, const Matrix& log_std, Rng& rng) {
  Matrix noise(mean.rows(), mean.cols());
  for (Eigen::Index n = 0; n < noise.cols(); ++n)
    for (Eigen::Index i = 0; i < noise.rows(); ++i) noise(i, n) = static_cast<float>(rng.normal());
  return reparameterize(mean, log_std, noise);
}

TanhGaussianSample reparameterize(const Matrix& mean, const Matrix& log_std, const Matrix& noise) {
  check_same_shape(mean, log_std, "tanh_gaussian::reparameterize");
  check_same_shape(mean, noise, "tanh_gaussian::reparameterize");
  TanhGaussianSample s;
  s.noise = noise;
  s.pre_tanh.resize(mean.rows(), mean.cols());
  s.action.resize(mean.rows(), mean.cols());
  s.log_prob.resize(mean.cols());
  for (Eigen::Index n = 0; n < mean.cols(); ++n) {
    double sum = 0.0;
    for (Eigen::Index i = 0; i < mean.rows(); ++i) {
      const double eps = noise(i, n);
      const double u = mean(i, n) + std::exp(double(log_std(i, n))) * eps;
      s.pre_tanh(i, n) = static_cast<float>(u);
      s.action(i, n) = static_cast<float>(std::tanh(u));
      sum += -0.5 * eps * eps - log_std(i, n) - kHalfLog2Pi - log_one_minus_tanh_squared(u);
    }
    s.log_prob(n) = static_cast<float>(sum);
  }
  return s;
}

void sample_backward(const Matrix& log_std, const TanhGaussianSample& s, const Matrix& grad_action,
                     const RowVector& grad_log_prob, Matrix* grad_mean, Matrix* grad_log_std) {
  check_same_shape(s.action, grad_action, "tanh_gaussian::sample_backward");
  check_same_shape(s.action, log_std, "tanh_gaussian::sample_backward");
  OFFROAD_CHECK(grad_log_prob.cols() == s.action.cols(), "one log-prob gradient per sample expected");
  grad_mean->resize(s.action.rows(), s.action.cols());
  grad_log_std->resize(s.action.rows(), s.action.cols());
  for (Eigen::Index n = 0; n < s.action.cols(); ++n) {
    for (Eigen::Index i = 0; i < s.action.rows(); ++i) {
      const double a = std::tanh(double(s.pre_tanh(i, n)));
      const double std_eps = std::exp(double(log_std(i, n))) * s.noise(i, n);  // du/dlog_std
      // With the noise fixed, log_prob depends on u only through -log(1 - tanh(u)^2), whose
      // derivative is 2 tanh(u); the action through tanh'(u) = 1 - a^2. Both reach u = mean +
      // std * noise, and log_prob also has the explicit -log_std term.
      const double grad_u = grad_action(i, n) * (1.0 - a * a) + grad_log_prob(n) * 2.0 * a;
      (*grad_mean)(i, n) = static_cast<float>(grad_u);
      (*grad_log_std)(i, n) = static_cast<float>(grad_u * std_eps - grad_log_prob(n));
    }
  }
}

namespace {
double clamped_atanh(float action) {
  const double limit = 1.0 - 1e-6;
  return std::atanh(std::clamp(double(action), -limit, limit));
}
}  // namespace

RowVector log_prob(const Matrix& mean, const Matrix& log_std, const Matrix& action) {
  check_same_shape(mean, log_std, "tanh_gaussian::log_prob");
  check_same_shape(mean, action, "tanh_gaussian::log_prob");
  RowVector out(mean.cols());
  for (Eigen::Index n = 0; n < mean.cols(); ++n) {
    double sum = 0.0;
    for (Eigen::Index i = 0; i < mean.rows(); ++i) {
      const double u = clamped_atanh(action(i, n));
      const double z = (u - mean(i, n)) * std::exp(-double(log_std(i, n)));
      sum += -0.5 * z * z - log_std(i, n) - kHalfLog2Pi - log_one_minus_tanh_squared(u);
    }
    out(n) = static_cast<float>(sum);
  }
  return out;
}

void log_prob_backward(const Matrix& mean, const Matrix& log_std, const Matrix& action,
                       const RowVector& grad_log_prob, Matrix* grad_mean, Matrix* grad_log_std) {
  check_same_shape(mean, log_std, "tanh_gaussian::log_prob_backward");
  check_same_shape(mean, action, "tanh_gaussian::log_prob_backward");
  OFFROAD_CHECK(grad_log_prob.cols() == mean.cols(), "one log-prob gradient per sample expected");
  grad_mean->resize(mean.rows(), mean.cols());
  grad_log_std->resize(mean.rows(), mean.cols());
  for (Eigen::Index n = 0; n < mean.cols(); ++n) {
    for (Eigen::Index i = 0; i < mean.rows(); ++i) {
      // With the action fixed, the tanh correction is a constant: this is the Gaussian on u.
      const double inv_std = std::exp(-double(log_std(i, n)));
      const double z = (clamped_atanh(action(i, n)) - mean(i, n)) * inv_std;
      (*grad_mean)(i, n) = static_cast<float>(grad_log_prob(n) * z * inv_std);
      (*grad_log_std)(i, n) = static_cast<float>(grad_log_prob(n) * (z * z - 1.0));
    }
  }
}

Matrix deterministic_action(const Matrix& mean) { return mean.array().tanh().matrix(); }

}  // namespace tanh_gaussian

}  // namespace offroad::nn
