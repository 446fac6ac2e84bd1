#include <gtest/gtest.h>

#include <cmath>

#include "gradient_check.h"
#include "nn/distributions.h"
#include "nn/normalizer.h"
#include "nn/optim.h"
#include "offroad/error.h"

namespace offroad::nn {
namespace {

using testing::expect_gradient;
using testing::random_matrix;

TEST(Adam, FitsASmallRegression) {
  Rng rng(1);
  Sequential net = make_mlp(1, {32, 32}, 1, Activation::kTanh, rng);
  Matrix x(1, 64), y(1, 64);
  for (int i = 0; i < 64; ++i) {
    x(0, i) = -2.0f + 4.0f * i / 63.0f;
    y(0, i) = std::sin(2.0f * x(0, i));
  }
  Adam adam(net.parameters(), {.learning_rate = 1e-2});
  auto mse = [&](Tape* tape) {
    const Matrix pred = net.forward(x, tape);
    return std::pair{(pred - y).squaredNorm() / 64.0, Matrix((pred - y) * (2.0f / 64.0f))};
  };
  const double initial = mse(nullptr).first;
  for (int step = 0; step < 600; ++step) {
    Tape tape;
    const auto [loss, grad] = mse(&tape);
    adam.zero_grad();
    net.backward(grad, tape);
    adam.step();
  }
  const double final_loss = mse(nullptr).first;
  EXPECT_LT(final_loss, initial / 10.0) << "initial " << initial << " final " << final_loss;
  EXPECT_EQ(adam.steps(), 600);
}

TEST(Adam, MinimisesAQuadraticAndItsFirstStepIsTheLearningRate) {
  Parameter p;
  p.reset(3, 1);
  p.value << 5.0f, -3.0f, 0.5f;
  std::vector<NamedParameter> params = {{"p", &p}};
  Adam adam(params, {.learning_rate = 0.1});
  Matrix scale(3, 1);
  scale << 1.0f, 10.0f, 100.0f;
  auto loss = [&] { return (p.value.array().square() * scale.array()).sum(); };
  const double initial = loss();
  p.grad = 2.0f * p.value.cwiseProduct(scale);
  const Matrix before = p.value;
  adam.step();
  // With bias correction, m_hat / sqrt(v_hat) = g / |g| on the first step: every coordinate moves
  // by exactly the learning rate, whatever its gradient's scale.
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(std::abs(p.value(i) - before(i)), 0.1, 1e-6);
  for (int step = 1; step < 300; ++step) {
    p.grad = 2.0f * p.value.cwiseProduct(scale);
    adam.step();
  }
  EXPECT_LT(loss(), initial * 1e-3);
  EXPECT_THROW(Adam(params, {.learning_rate = -1.0}), InputError);
  EXPECT_THROW(Adam(params, {.beta1 = 1.0}), InputError);
}

TEST(GradClip, CapsTheGlobalNormExactly) {
  Rng rng(2);
  Sequential net = make_mlp(3, {5}, 2, Activation::kRelu, rng);
  auto params = net.parameters();
  for (auto& p : params) p.parameter->grad = random_matrix(p.parameter->grad.rows(), p.parameter->grad.cols(), rng);
  const double norm = global_grad_norm(params);
  ASSERT_GT(norm, 1.0);
  const Matrix first_before = params[0].parameter->grad;
  EXPECT_DOUBLE_EQ(clip_grad_norm(params, 0.5), norm);
  EXPECT_NEAR(global_grad_norm(params), 0.5, 0.5 * 1e-6);
  // the direction is kept
  EXPECT_LT((params[0].parameter->grad - first_before * float(0.5 / norm)).cwiseAbs().maxCoeff(), 1e-6f);
  // below the cap nothing changes
  const Matrix unchanged = params[0].parameter->grad;
  EXPECT_NEAR(clip_grad_norm(params, 10.0), 0.5, 1e-6);
  EXPECT_TRUE(params[0].parameter->grad == unchanged);
}

TEST(TargetNetworks, CopyAndPolyakAverage) {
  Rng rng(3);
  Sequential q = make_mlp(4, {8}, 1, Activation::kRelu, rng);
  Sequential target = make_mlp(4, {8}, 1, Activation::kRelu, rng);
  const Matrix q0 = q.parameters()[0].parameter->value, t0 = target.parameters()[0].parameter->value;
  polyak_update(q, target, 0.25);
  EXPECT_LT((target.parameters()[0].parameter->value - (0.75f * t0 + 0.25f * q0)).cwiseAbs().maxCoeff(), 1e-6f);
  copy_parameters(q, target);
  const Matrix x = random_matrix(4, 3, rng);
  EXPECT_TRUE(target.forward(x) == q.forward(x));
  Sequential other = make_mlp(4, {9}, 1, Activation::kRelu, rng);
  EXPECT_THROW(copy_parameters(q, other), std::logic_error);
}

// The PPO objective of one minibatch, written out as in the paper, differentiated by hand through
// the actor MLP, the log-std and the critic MLP, against finite differences of the same function.
TEST(CompositeLoss, PpoClippedSurrogateGradientsMatchFiniteDifferences) {
  Rng rng(4);
  const int obs = 5, act = 2, batch = 6;
  Sequential actor = make_mlp(obs, {8}, act, Activation::kTanh, rng, 0.5);
  Sequential critic = make_value_head(obs, {8}, Activation::kTanh, rng);
  DiagonalGaussian dist(act, -0.2);
  const Matrix states = random_matrix(obs, batch, rng);
  const Matrix actions = random_matrix(act, batch, rng);
  const RowVector advantages = random_matrix(1, batch, rng);
  const RowVector returns = random_matrix(1, batch, rng);
  const double clip = 0.2, value_coef = 0.5, entropy_coef = 0.01;
  // Old log-probs put half the ratios well inside [0.8, 1.2] and half well outside, so every branch
  // of min/clip is exercised and no finite-difference probe crosses a kink.
  RowVector old_log_prob = dist.log_prob(actor.forward(states), actions);
  for (int j = 0; j < batch; ++j) old_log_prob(j) += (j % 2 ? 0.5f : -0.03f) * (j % 3 ? 1.0f : -1.0f);

  auto loss_and_grads = [&](bool backward) {
    Tape actor_tape, critic_tape;
    const Matrix mean = actor.forward(states, &actor_tape);
    const Matrix value = critic.forward(states, &critic_tape);
    const RowVector log_prob = dist.log_prob(mean, actions);
    double policy_loss = 0.0, value_loss = 0.0;
    RowVector grad_log_prob(batch);
    Matrix grad_value(1, batch);
    for (int j = 0; j < batch; ++j) {
      const double ratio = std::exp(double(log_prob(j)) - old_log_prob(j));
      const double unclipped = ratio * advantages(j);
      const double clipped = std::clamp(ratio, 1.0 - clip, 1.0 + clip) * advantages(j);
      policy_loss -= std::min(unclipped, clipped) / batch;
      // the gradient flows only when the unclipped term is the minimum
      grad_log_prob(j) = unclipped <= clipped ? static_cast<float>(-advantages(j) * ratio / batch) : 0.0f;
      const double err = value(0, j) - returns(j);
      value_loss += err * err / batch;
      grad_value(0, j) = static_cast<float>(value_coef * 2.0 * err / batch);
    }
    const double loss = policy_loss + value_coef * value_loss - entropy_coef * dist.entropy();
    if (backward) {
      actor.zero_grad();
      critic.zero_grad();
      dist.zero_grad();
      actor.backward(dist.log_prob_backward(mean, actions, grad_log_prob), actor_tape);
      dist.entropy_backward(-entropy_coef);
      critic.backward(grad_value, critic_tape);
    }
    return loss;
  };
  loss_and_grads(true);
  auto loss = [&] { return loss_and_grads(false); };
  for (const auto& p : collect_parameters({{"actor", &actor}, {"critic", &critic}, {"dist", &dist}})) {
    const Matrix analytic = p.parameter->grad;
    ASSERT_GT(analytic.norm(), 0.0f) << p.name;
    expect_gradient(p.name, p.parameter->value, analytic, loss);
  }
}

TEST(RunningNormalizer, MatchesBatchStatisticsWhateverTheSplit) {
  Rng rng(5);
  Matrix data = random_matrix(3, 101, rng);
  data.row(0).array() = data.row(0).array() * 4.0f + 10.0f;
  RunningNormalizer whole(3), parts(3);
  whole.update(data);
  parts.update(data.leftCols(1));
  parts.update(data.middleCols(1, 60));
  parts.update(data.rightCols(40));
  const Eigen::MatrixXd d = data.cast<double>();
  const Eigen::VectorXd mean = d.rowwise().mean();
  const Eigen::VectorXd var = (d.colwise() - mean).array().square().rowwise().mean();
  EXPECT_LT((parts.mean() - mean).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((parts.variance() - var).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((whole.variance() - var).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_DOUBLE_EQ(parts.count(), 101.0);
  const Matrix z = parts.normalize(data);
  EXPECT_NEAR(z.row(0).cast<double>().mean(), 0.0, 1e-5);
  EXPECT_NEAR(z.row(0).cast<double>().squaredNorm() / 101.0, 1.0, 1e-4);
  RunningNormalizer clipped(1, 2.0);
  Matrix few(1, 2);
  few << 0.0f, 1.0f;
  clipped.update(few);
  Matrix far(1, 1);
  far << 100.0f;
  EXPECT_FLOAT_EQ(clipped.normalize(far)(0), 2.0f);
}

}  // namespace
}  // namespace offroad::nn
