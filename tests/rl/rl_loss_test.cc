// The PPO and TAD losses: values against their formulas, gradients against finite differences,
// and the properties docs/method.md asks of the TAD loss ("The TADPO objective", "Pitfalls").
#include <gtest/gtest.h>

#include <cmath>

#include "../nn/gradient_check.h"
#include "rl/losses.h"
#include "rl/tadpo.h"
#include "offroad/error.h"
#include "smooth_network.h"

namespace offroad::rl {
namespace {

using nn::testing::expect_gradient;
using nn::testing::random_matrix;
using testing::smooth_config;

// A minibatch whose ratios sit well inside or well outside the clip range (and whose old values
// sit well inside or outside the value clip), so a finite-difference step never crosses a kink.
Minibatch ppo_batch(const ActorCritic& policy, int n, Rng& rng) {
  Minibatch b;
  b.observations = ObservationBatch::zeros(policy.layout(), n);
  b.observations.vector = random_matrix(policy.layout().vector_size, n, rng);
  if (policy.layout().has_image()) b.observations.image = random_matrix(policy.layout().image_size(), n, rng, 0.5);
  const ActorCriticOutput out = policy.forward(b.observations.vector, b.observations.image, nullptr);
  b.actions = out.mean + random_matrix(policy.action_size(), n, rng, 0.7);
  const nn::RowVector log_prob = policy.distribution().log_prob(out.mean, b.actions);
  const float ratio_offsets[] = {-0.6f, -0.05f, 0.05f, 0.6f};
  const float value_offsets[] = {-0.6f, 0.03f, 0.6f};
  b.old_log_probs.resize(n);
  b.old_values.resize(n);
  b.advantages = random_matrix(1, n, rng);
  b.returns.resize(n);
  for (int i = 0; i < n; ++i) {
    b.old_log_probs(i) = log_prob(i) - ratio_offsets[i % 4];
    b.old_values(i) = out.value(i) + value_offsets[i % 3];
    b.returns(i) = out.value(i) + (i % 2 ? 2.0f : -1.5f);
  }
  return b;
}

TEST(PpoLoss, GradientThroughTheWholeActorCriticMatchesFiniteDifferences) {
  const ObservationLayout layout{3, 2, 6, 6, 0};
  ActorCritic policy(layout, 2, smooth_config(), 11);
  Rng rng(5);
  const Minibatch batch = ppo_batch(policy, 12, rng);
  PpoLossConfig config;
  config.clip_value_loss = true;
  config.ent_coef = 0.05;
  policy.zero_grad();
  const LossTerms terms = ppo_loss(policy, batch, config, true);
  EXPECT_GT(terms.clip_fraction, 0.2);  // both clipped and unclipped samples are exercised
  EXPECT_LT(terms.clip_fraction, 0.8);
  auto loss = [&] { return ppo_loss(policy, batch, config, false).total; };
  EXPECT_NEAR(loss(), terms.total, 1e-9);
  for (const nn::NamedParameter& p : policy.parameters()) {
    const nn::Matrix analytic = p.parameter->grad;
    EXPECT_GT(analytic.norm(), 0.0) << p.name;
    expect_gradient(p.name, p.parameter->value, analytic, loss, p.parameter->value.size() > 60 ? 7 : 1);
  }
}

TEST(PpoLoss, ValueMatchesTheClippedSurrogateByHand) {
  ActorCriticConfig c = smooth_config();
  ActorCritic policy({2, 0, 0, 0, 0}, 1, c, 3);
  Rng rng(9);
  Minibatch b = ppo_batch(policy, 4, rng);
  const ActorCriticOutput out = policy.forward(b.observations.vector, b.observations.image, nullptr);
  const nn::RowVector lp = policy.distribution().log_prob(out.mean, b.actions);
  PpoLossConfig config;
  config.normalize_advantages = false;
  config.vf_coef = 0.5;
  double pg = 0, vl = 0;
  for (int i = 0; i < 4; ++i) {
    const double r = std::exp(double(lp(i)) - b.old_log_probs(i));
    const double a = b.advantages(i);
    pg += std::max(-a * r, -a * std::clamp(r, 0.8, 1.2)) / 4;
    vl += 0.5 * std::pow(out.value(i) - b.returns(i), 2) / 4;
  }
  const LossTerms terms = ppo_loss(policy, b, config, false);
  EXPECT_NEAR(terms.policy_loss, pg, 1e-5);
  EXPECT_NEAR(terms.value_loss, vl, 1e-5);
  EXPECT_NEAR(terms.total, pg + 0.5 * vl, 1e-5);
  EXPECT_NEAR(terms.clip_fraction, 0.5, 1e-12);  // offsets +-0.6 are outside the clip range
}

// A one-action policy whose mean and value are constants (zero last-layer weights), so log pi and
// V are known in closed form.
ActorCritic constant_policy(float mean, float value) {
  ActorCriticConfig c = smooth_config();
  c.initial_log_std = 0.0;
  ActorCritic policy({2, 0, 0, 0, 0}, 1, c, 1);
  auto& actor_out = static_cast<nn::Linear&>(policy.actor().layer(policy.actor().size() - 1));
  actor_out.weight().value.setZero();
  actor_out.bias().value.setConstant(mean);
  auto& critic_out = static_cast<nn::Linear&>(policy.critic().layer(policy.critic().size() - 1));
  critic_out.weight().value.setZero();
  critic_out.bias().value.setConstant(value);
  return policy;
}

TEST(TadLoss, ValueOfAHandMadeMinibatchMatchesTheFormula) {
  ActorCritic policy = constant_policy(0.0f, 1.0f);  // mean 0, std 1, V = 1
  Minibatch b;
  b.observations = ObservationBatch::zeros(policy.layout(), 4);
  b.actions.resize(1, 4);
  b.actions << 0.0f, 1.0f, 0.5f, -1.0f;
  const double log_pi[] = {-0.918938533, -1.418938533, -1.043938533, -1.418938533};  // -a^2/2 - log sqrt(2 pi)
  const double rho[] = {0.5, 1.1, 2.0, 0.9};
  b.old_log_probs.resize(4);
  for (int i = 0; i < 4; ++i) b.old_log_probs(i) = float(log_pi[i] - std::log(rho[i]));
  b.returns.resize(4);
  b.returns << 3.0f, 0.0f, 4.0f, 2.0f;      // D = G - 1 = {2, -1, 3, 1}
  b.advantages.resize(4);
  b.advantages << 0.5f, 0.5f, 0.5f, 0.5f;  // mean 0.5
  b.old_values = nn::RowVector::Zero(4);
  // std(D) (n - 1) = sqrt(((2-1.25)^2 + (-1-1.25)^2 + (3-1.25)^2 + (1-1.25)^2) / 3) = sqrt(8.75 / 3)
  const double sd = std::sqrt(8.75 / 3.0);
  const double d_hat[] = {1.5 / sd, -1.5 / sd, 2.5 / sd, 0.5 / sd};
  // terms: max(0, d_hat * min(rho, 1.2)): {0.5 d0, 0, 1.2 d2, 0.9 d3}
  const double l_tad = -(0.5 * d_hat[0] + 1.2 * d_hat[2] + 0.9 * d_hat[3]) / 4.0;
  TadLossConfig config;  // tad_coef 0.4, teacher_ent_coef 0.001, eps_t 0.2
  const double entropy = 0.5 + 0.5 * std::log(2.0 * M_PI);
  const LossTerms terms = tad_loss(policy, b, config, false);
  EXPECT_NEAR(terms.policy_loss, l_tad, 1e-5);
  EXPECT_NEAR(terms.entropy, entropy, 1e-6);
  EXPECT_NEAR(terms.total, 0.4 * l_tad - 0.001 * entropy, 1e-5);
  EXPECT_NEAR(terms.clip_fraction, 0.25, 1e-12);   // rho = 2 is capped
  EXPECT_NEAR(terms.active_fraction, 0.5, 1e-12);  // samples 0 and 3
}

Minibatch tad_batch(const ActorCritic& policy, int n, Rng& rng, double log_rho_spread) {
  Minibatch b = ppo_batch(policy, n, rng);
  const ActorCriticOutput out = policy.forward(b.observations.vector, b.observations.image, nullptr);
  const nn::RowVector lp = policy.distribution().log_prob(out.mean, b.actions);
  // log rho alternates between clearly below and clearly above log(1.2), away from the kink.
  for (int i = 0; i < n; ++i) b.old_log_probs(i) = lp(i) - float(i % 3 == 0 ? log_rho_spread : -0.3);
  b.returns = out.value + random_matrix(1, n, rng, 2.0);
  b.advantages = random_matrix(1, n, rng);
  return b;
}

TEST(TadLoss, PolicyGradientMatchesFiniteDifferences) {
  // No encoder, so every actor parameter influences the loss only through log pi: the finite
  // difference then sees exactly the (non-detached) policy path.
  ActorCritic policy({4, 0, 0, 0, 0}, 2, smooth_config(), 21);
  Rng rng(8);
  const Minibatch batch = tad_batch(policy, 16, rng, 0.6);
  const TadLossConfig config{0.4, 0.01, 0.2};
  policy.zero_grad();
  const LossTerms terms = tad_loss(policy, batch, config, true);
  EXPECT_GT(terms.active_fraction, 0.1);
  EXPECT_GT(terms.clip_fraction, 0.1);
  auto loss = [&] { return tad_loss(policy, batch, config, false).total; };
  for (const nn::NamedParameter& p : policy.parameters()) {
    if (p.name.rfind("critic.", 0) == 0) continue;
    const nn::Matrix analytic = p.parameter->grad;
    EXPECT_GT(analytic.norm(), 0.0) << p.name;
    expect_gradient(p.name, p.parameter->value, analytic, loss);
  }
}

TEST(TadLoss, GivesTheValueNetworkExactlyZeroGradient) {
  ActorCritic policy({3, 2, 6, 6, 0}, 2, smooth_config(), 4);
  Rng rng(2);
  const Minibatch batch = tad_batch(policy, 10, rng, 0.6);
  policy.zero_grad();
  tad_loss(policy, batch, TadLossConfig{}, true);
  int critic = 0;
  for (const nn::NamedParameter& p : policy.parameters()) {
    if (p.name.rfind("critic.", 0) == 0) {
      ++critic;
      EXPECT_EQ(p.parameter->grad.cwiseAbs().maxCoeff(), 0.0f) << p.name;
    } else {
      EXPECT_GT(p.parameter->grad.norm(), 0.0) << p.name << " (policy and encoder do learn)";
    }
  }
  EXPECT_GT(critic, 0);
}

TEST(TadLoss, SamplesWithNonPositiveDHatContributeNothing) {
  ActorCritic policy({4, 0, 0, 0, 0}, 2, smooth_config(), 6);
  Rng rng(12);
  Minibatch batch = tad_batch(policy, 12, rng, 0.6);
  const ActorCriticOutput out = policy.forward(batch.observations.vector, batch.observations.image, nullptr);
  const nn::RowVector d = batch.returns - out.value;
  const double mean_a = row_mean(batch.advantages);
  int changed = 0;
  policy.zero_grad();
  const LossTerms before = tad_loss(policy, batch, TadLossConfig{}, true);
  std::vector<nn::Matrix> grads_before;
  for (const nn::NamedParameter& p : policy.parameters()) grads_before.push_back(p.parameter->grad);
  // Moving rho of every sample with D_hat <= 0 changes neither the loss nor its gradient.
  for (int i = 0; i < batch.size(); ++i)
    if (d(i) - mean_a <= 0) {
      batch.old_log_probs(i) -= 0.25f;
      ++changed;
    }
  ASSERT_GT(changed, 0);
  ASSERT_LT(changed, batch.size());
  policy.zero_grad();
  const LossTerms after = tad_loss(policy, batch, TadLossConfig{}, true);
  EXPECT_DOUBLE_EQ(before.total, after.total);
  const auto params = policy.parameters();
  for (size_t k = 0; k < params.size(); ++k)
    EXPECT_TRUE(params[k].parameter->grad == grads_before[k]) << params[k].name;
}

TEST(TadLoss, GradientVanishesOnceRhoExceedsTheCap) {
  ActorCritic policy({4, 0, 0, 0, 0}, 2, smooth_config(), 7);
  Rng rng(13);
  Minibatch batch = tad_batch(policy, 8, rng, 0.6);
  const ActorCriticOutput out = policy.forward(batch.observations.vector, batch.observations.image, nullptr);
  const nn::RowVector lp = policy.distribution().log_prob(out.mean, batch.actions);
  TadLossConfig config;
  config.teacher_ent_coef = 0.0;  // isolate L_TAD
  auto total_grad_norm = [&] {
    policy.zero_grad();
    tad_loss(policy, batch, config, true);
    double sum = 0;
    for (const nn::NamedParameter& p : policy.parameters()) sum += p.parameter->grad.squaredNorm();
    return std::sqrt(sum);
  };
  // rho = 1.25 for all: above 1 + eps_T = 1.2, so nothing pulls any more.
  for (int i = 0; i < batch.size(); ++i) batch.old_log_probs(i) = lp(i) - float(std::log(1.25));
  EXPECT_EQ(total_grad_norm(), 0.0);
  EXPECT_LT(tad_loss(policy, batch, config, false).total, 0.0) << "the capped terms still count in the value";
  // rho = 1.15: just below the cap, the samples with D_hat > 0 pull again.
  for (int i = 0; i < batch.size(); ++i) batch.old_log_probs(i) = lp(i) - float(std::log(1.15));
  EXPECT_GT(total_grad_norm(), 0.0);
}

TEST(TadpoSchedule, UsesPAndFallsBackToStudentMinibatches) {
  Rng rng(1);
  auto count = [](const std::vector<MinibatchSource>& order, MinibatchSource s) {
    return static_cast<int>(std::count(order.begin(), order.end(), s));
  };
  // p = 0: student only; the epoch has exactly the student minibatches.
  auto order = tadpo_schedule(8, 8, 0.0, rng);
  EXPECT_EQ(count(order, MinibatchSource::student), 8);
  EXPECT_EQ(count(order, MinibatchSource::teacher), 0);
  // p = 1: teacher minibatches first until they run out, then the remaining student ones.
  order = tadpo_schedule(5, 2, 1.0, rng);
  ASSERT_EQ(order.size(), 7u);
  EXPECT_EQ(order[0], MinibatchSource::teacher);
  EXPECT_EQ(order[1], MinibatchSource::teacher);
  for (size_t i = 2; i < order.size(); ++i) EXPECT_EQ(order[i], MinibatchSource::student);
  // p = 0.5 with plenty of teacher data: the share of teacher choices among all draws is about p.
  order = tadpo_schedule(4000, 100000, 0.5, rng);
  EXPECT_EQ(count(order, MinibatchSource::student), 4000);
  const double share = double(count(order, MinibatchSource::teacher)) / order.size();
  EXPECT_NEAR(share, 0.5, 0.02);
  order = tadpo_schedule(4000, 100000, 0.2, rng);
  EXPECT_NEAR(double(count(order, MinibatchSource::teacher)) / order.size(), 0.2, 0.02);
  // Same seed, same schedule.
  Rng a(77), b(77);
  EXPECT_EQ(tadpo_schedule(20, 20, 0.5, a), tadpo_schedule(20, 20, 0.5, b));
  EXPECT_THROW(tadpo_schedule(2, 2, 1.5, rng), InputError);
}

TEST(ActorCritic, CheckpointRoundTripReproducesOutputsAndNormalizer) {
  const ObservationLayout layout{3, 2, 6, 6, 0};
  ActorCriticConfig config = smooth_config();
  config.normalize_observations = true;
  ActorCritic a(layout, 2, config, 31);
  Rng rng(4);
  a.update_normalizer(random_matrix(3, 50, rng, 3.0));
  nn::CheckpointWriter writer(nn::TrainingMetadata{"ppo", 31, 100, "", "", to_json(config)});
  a.save_to(writer, "policy");
  const nn::CheckpointReader reader(writer.serialize(), "memory");
  const JsonDocument doc = JsonDocument::parse(reader.metadata().extra.dump(), "extra");
  ActorCritic b(layout, 2, actor_critic_config_from_json(doc.root()), 99);
  b.load_from(reader, "policy");
  ObservationBatch obs = ObservationBatch::zeros(layout, 4);
  obs.vector = random_matrix(3, 4, rng, 3.0);
  obs.image = random_matrix(layout.image_size(), 4, rng);
  const nn::Matrix ya = a.forward(a.normalize(obs.vector), obs.image, nullptr).mean;
  EXPECT_TRUE(ya == b.forward(b.normalize(obs.vector), obs.image, nullptr).mean);
  EXPECT_TRUE(a.act_deterministic(obs) == b.act_deterministic(obs));
  ActorCritic other(layout, 3, config, 1);
  EXPECT_THROW(other.load_from(reader, "policy"), InputError);
}

}  // namespace
}  // namespace offroad::rl
