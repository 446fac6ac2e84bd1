#include <gtest/gtest.h>

#include <cmath>

#include "gradient_check.h"
#include "nn/distributions.h"

namespace offroad::nn {
namespace {

using testing::expect_gradient;
using testing::random_matrix;
using testing::weighted_sum;

constexpr double kLog2Pi = 1.8378770664093454836;

TEST(DiagonalGaussian, LogProbAndEntropyMatchClosedForms) {
  DiagonalGaussian dist(2, 0.0);
  dist.log_std().value << std::log(0.5f), std::log(2.0f);
  Matrix mean(2, 1), action(2, 1);
  mean << 1.0f, -1.0f;
  action << 1.5f, 1.0f;
  // z = (0.5 / 0.5, 2 / 2) = (1, 1)
  const double expected = -0.5 - std::log(0.5) - 0.5 - std::log(2.0) - kLog2Pi;
  EXPECT_NEAR(dist.log_prob(mean, action)(0), expected, 1e-6);
  EXPECT_NEAR(dist.entropy(), std::log(0.5) + std::log(2.0) + 1.0 + kLog2Pi, 1e-6);
}

TEST(DiagonalGaussian, SamplesHaveTheMeanStdAndEntropy) {
  DiagonalGaussian dist(2, 0.0);
  dist.log_std().value << std::log(0.3f), std::log(1.7f);
  const int n = 20000;
  Matrix mean(2, n);
  mean.row(0).setConstant(2.0f);
  mean.row(1).setConstant(-1.0f);
  Rng rng(5);
  const Matrix a = dist.sample(mean, rng);
  const Eigen::VectorXd m = a.cast<double>().rowwise().mean();
  const Eigen::VectorXd sd = ((a.cast<double>().colwise() - m).array().square().rowwise().mean()).sqrt();
  EXPECT_NEAR(m(0), 2.0, 0.02);
  EXPECT_NEAR(m(1), -1.0, 0.05);
  EXPECT_NEAR(sd(0), 0.3, 0.01);
  EXPECT_NEAR(sd(1), 1.7, 0.03);
  // Monte Carlo entropy -E[log p]
  EXPECT_NEAR(-dist.log_prob(mean, a).cast<double>().mean(), dist.entropy(), 0.03);
  Rng again(5);
  EXPECT_TRUE(dist.sample(mean, again) == a);
}

TEST(DiagonalGaussian, LogProbAndEntropyGradientsMatchFiniteDifferences) {
  Rng rng(7);
  DiagonalGaussian dist(3, -0.3);
  dist.log_std().value = random_matrix(3, 1, rng, 0.3);
  Matrix mean = random_matrix(3, 4, rng);
  const Matrix actions = random_matrix(3, 4, rng);
  const RowVector weights = random_matrix(1, 4, rng);
  const double entropy_weight = 0.7;
  auto loss = [&] {
    return weighted_sum(dist.log_prob(mean, actions), weights) + entropy_weight * dist.entropy();
  };
  dist.zero_grad();
  const Matrix grad_mean = dist.log_prob_backward(mean, actions, weights);
  dist.entropy_backward(entropy_weight);
  expect_gradient("mean", mean, grad_mean, loss);
  const Matrix grad_log_std = dist.log_std().grad;
  expect_gradient("log_std", dist.log_std().value, grad_log_std, loss);
}

TEST(TanhGaussian, DensityIntegratesToOne) {
  // The tanh correction makes exp(log_prob) a density on (-1, 1); without it the integral would be
  // E[1 - tanh(u)^2], far below 1.
  for (auto [mu, log_std] : {std::pair{0.3f, 0.0f}, std::pair{-1.2f, -0.5f}, std::pair{1.0f, -0.3f}}) {
    const int n = 40000;
    Matrix mean = Matrix::Constant(1, n, mu), ls = Matrix::Constant(1, n, log_std), a(1, n);
    // integrate over a on the grid a = tanh(t), da = (1 - a^2) dt, which is fine near +-1 where the
    // density piles up; |t| < 6 holds all but ~1e-6 of the mass for these parameters
    const double t_lo = -6.0, t_hi = 6.0, dt = (t_hi - t_lo) / n;
    for (int i = 0; i < n; ++i) a(0, i) = static_cast<float>(std::tanh(t_lo + (i + 0.5) * dt));
    const RowVector lp = tanh_gaussian::log_prob(mean, ls, a);
    double integral = 0.0;
    for (int i = 0; i < n; ++i) {
      const double ai = std::tanh(t_lo + (i + 0.5) * dt);
      integral += std::exp(double(lp(i))) * (1.0 - ai * ai) * dt;
    }
    EXPECT_NEAR(integral, 1.0, 2e-3) << "mean " << mu << " log_std " << log_std;
  }
}

TEST(TanhGaussian, SampleLogProbAgreesWithLogProbOfTheAction) {
  Rng rng(9);
  const Matrix mean = random_matrix(2, 50, rng, 0.5), log_std = random_matrix(2, 50, rng, 0.3);
  const TanhGaussianSample s = tanh_gaussian::sample(mean, log_std, rng);
  EXPECT_LT(s.action.cwiseAbs().maxCoeff(), 1.0f);
  EXPECT_LT((s.action - s.pre_tanh.array().tanh().matrix()).cwiseAbs().maxCoeff(), 1e-6f);
  const RowVector direct = tanh_gaussian::log_prob(mean, log_std, s.action);
  EXPECT_LT((direct - s.log_prob).cwiseAbs().maxCoeff(), 2e-3f);
}

TEST(TanhGaussian, LargeMeansStayFinite) {
  const Matrix mean = Matrix::Constant(2, 3, 12.0f), log_std = Matrix::Constant(2, 3, -3.0f);
  Rng rng(1);
  const TanhGaussianSample s = tanh_gaussian::sample(mean, log_std, rng);
  EXPECT_TRUE(s.log_prob.allFinite());
  EXPECT_TRUE(tanh_gaussian::log_prob(mean, log_std, s.action).allFinite());
}

TEST(TanhGaussian, ReparameterisedGradientsMatchFiniteDifferences) {
  Rng rng(10);
  Matrix mean = random_matrix(2, 5, rng, 0.8), log_std = random_matrix(2, 5, rng, 0.3);
  const Matrix noise = random_matrix(2, 5, rng);
  const Matrix action_weights = random_matrix(2, 5, rng);
  const RowVector log_prob_weights = random_matrix(1, 5, rng);
  // like SAC's actor loss: alpha * log_prob - Q(s, a), with a linear stand-in for Q
  auto loss = [&] {
    const TanhGaussianSample s = tanh_gaussian::reparameterize(mean, log_std, noise);
    return weighted_sum(s.action, action_weights) + weighted_sum(s.log_prob, log_prob_weights);
  };
  const TanhGaussianSample s = tanh_gaussian::reparameterize(mean, log_std, noise);
  Matrix grad_mean, grad_log_std;
  tanh_gaussian::sample_backward(log_std, s, action_weights, log_prob_weights, &grad_mean, &grad_log_std);
  expect_gradient("mean", mean, grad_mean, loss);
  expect_gradient("log_std", log_std, grad_log_std, loss);
}

TEST(TanhGaussian, LogProbGradientsMatchFiniteDifferences) {
  Rng rng(11);
  Matrix mean = random_matrix(3, 4, rng, 0.8), log_std = random_matrix(3, 4, rng, 0.3);
  const Matrix action = (random_matrix(3, 4, rng).array().tanh() * 0.95f).matrix();
  const RowVector weights = random_matrix(1, 4, rng);
  auto loss = [&] { return weighted_sum(tanh_gaussian::log_prob(mean, log_std, action), weights); };
  Matrix grad_mean, grad_log_std;
  tanh_gaussian::log_prob_backward(mean, log_std, action, weights, &grad_mean, &grad_log_std);
  expect_gradient("mean", mean, grad_mean, loss);
  expect_gradient("log_std", log_std, grad_log_std, loss);
}

}  // namespace
}  // namespace offroad::nn
