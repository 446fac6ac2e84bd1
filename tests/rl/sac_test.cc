// SAC (sac.h) and its replay buffer: loss gradients against finite differences, each update
// lowering its own loss, the direction of the entropy tuning, the teacher half of sac+teacher, the
// actor as a checkpointed policy, and learning the point-mass task (rl_point_mass.h).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "../nn/gradient_check.h"
#include "rl/policy.h"
#include "rl/actor_critic_pass.h"
#include "rl/sac.h"
#include "rl/sac_shards.h"
#include "offroad/error.h"
#include "rl_point_mass.h"

namespace offroad::rl {
namespace {

using nn::testing::expect_gradient;
using nn::testing::random_matrix;
using testing::make_point_mass_envs;
using testing::PointMassEnv;

SacNetworkConfig small_network() {
  SacNetworkConfig c;
  c.actor_hidden = {8};
  c.critic_hidden = {8};
  c.activation = nn::Activation::kTanh;  // smooth, so finite differences see no kinks
  c.normalize_observations = false;
  c.encoder.convs = {{3, 3, 2}};
  c.encoder.features = 5;
  c.encoder.activation = nn::Activation::kTanh;
  return c;
}

const ObservationLayout kImageLayout{3, 2, 6, 6, 0};

ReplayBatch random_batch(const ObservationLayout& layout, int n, Rng& rng) {
  ReplayBatch b;
  b.observations = ObservationBatch::zeros(layout, n);
  b.next_observations = ObservationBatch::zeros(layout, n);
  b.observations.vector = random_matrix(layout.vector_size, n, rng);
  b.next_observations.vector = random_matrix(layout.vector_size, n, rng);
  if (layout.has_image()) {
    b.observations.image = random_matrix(layout.image_size(), n, rng, 0.5);
    b.next_observations.image = random_matrix(layout.image_size(), n, rng, 0.5);
  }
  b.actions = random_matrix(2, n, rng, 0.5).array().tanh().matrix();
  b.rewards = random_matrix(1, n, rng);
  b.terminated = nn::RowVector::Zero(n);
  for (int j = 0; j < n; j += 4) b.terminated(j) = 1.0f;
  return b;
}

TEST(SacLoss, CriticGradientMatchesFiniteDifferencesAndSkipsTheTarget) {
  SacAgent agent(kImageLayout, 2, small_network(), 0.3, 11);
  // A target that differs from the critic, so the test would notice the two being confused.
  for (nn::NamedParameter& p : agent.target_critic.parameters()) p.parameter->value.array() += 0.05f;
  Rng rng(5);
  const ReplayBatch batch = random_batch(kImageLayout, 10, rng);
  const nn::Matrix noise = random_matrix(2, 10, rng);
  agent.critic.zero_grad();
  agent.target_critic.zero_grad();
  agent.actor.zero_grad();
  const double value = critic_loss(agent, batch, noise, 0.9, true);
  auto loss = [&] { return critic_loss(agent, batch, noise, 0.9, false); };
  EXPECT_NEAR(loss(), value, 1e-9);
  for (const nn::NamedParameter& p : agent.critic.parameters()) {
    const nn::Matrix analytic = p.parameter->grad;
    EXPECT_GT(analytic.norm(), 0.0) << p.name;
    expect_gradient(p.name, p.parameter->value, analytic, loss, p.parameter->value.size() > 60 ? 5 : 1);
  }
  for (const nn::NamedParameter& p : agent.target_critic.parameters()) EXPECT_EQ(p.parameter->grad.norm(), 0.0) << p.name;
  for (const nn::NamedParameter& p : agent.actor.parameters()) EXPECT_EQ(p.parameter->grad.norm(), 0.0) << p.name;
}

TEST(SacLoss, CriticTargetMatchesTheFormulaByHand) {
  SacNetworkConfig c = small_network();
  const ObservationLayout layout{3, 0, 0, 0, 0};
  SacAgent agent(layout, 2, c, 0.5, 3);
  Rng rng(8);
  const ReplayBatch b = random_batch(layout, 4, rng);
  const nn::Matrix noise = random_matrix(2, 4, rng);
  const SacActor::Output next = agent.actor.forward(b.next_observations.vector, nn::Matrix(), nullptr);
  const nn::TanhGaussianSample s = nn::tanh_gaussian::reparameterize(next.mean, next.log_std, noise);
  const auto tq = agent.target_critic.heads(b.next_observations.vector, s.action, nullptr);
  const auto q = agent.critic.heads(b.observations.vector, b.actions, nullptr);
  double expected = 0;
  for (int j = 0; j < 4; ++j) {
    const double y = b.rewards(j) + 0.9 * (1 - b.terminated(j)) * (std::min(tq.q1(j), tq.q2(j)) - 0.5 * s.log_prob(j));
    expected += 0.5 * (std::pow(q.q1(j) - y, 2) + std::pow(q.q2(j) - y, 2)) / 4;
  }
  EXPECT_NEAR(critic_loss(agent, b, noise, 0.9, false), expected, 1e-5);
}

TEST(SacLoss, ActorGradientMatchesFiniteDifferencesAndLeavesTheCriticAlone) {
  SacAgent agent(kImageLayout, 2, small_network(), 0.3, 12);
  Rng rng(6);
  const ReplayBatch batch = random_batch(kImageLayout, 10, rng);
  const nn::Matrix noise = random_matrix(2, 10, rng);
  agent.actor.zero_grad();
  agent.critic.zero_grad();
  nn::RowVector log_probs;
  const double value = actor_loss(agent, batch, noise, true, &log_probs);
  EXPECT_EQ(log_probs.cols(), 10);
  auto loss = [&] { return actor_loss(agent, batch, noise, false); };
  EXPECT_NEAR(loss(), value, 1e-9);
  for (const nn::NamedParameter& p : agent.actor.parameters()) {
    const nn::Matrix analytic = p.parameter->grad;
    EXPECT_GT(analytic.norm(), 0.0) << p.name;
    expect_gradient(p.name, p.parameter->value, analytic, loss, p.parameter->value.size() > 60 ? 5 : 1);
  }
  for (const nn::NamedParameter& p : agent.critic.parameters()) EXPECT_EQ(p.parameter->grad.norm(), 0.0) << p.name;
}

TEST(SacLoss, AlphaGradientMatchesFiniteDifferences) {
  SacAgent agent({2, 0, 0, 0, 0}, 2, small_network(), 0.2, 1);
  const nn::RowVector log_probs = (nn::RowVector(3) << -1.0f, 0.5f, -3.0f).finished();
  agent.log_alpha.grad.setZero();
  alpha_loss(agent, log_probs, -2.0, true);
  const nn::Matrix analytic = agent.log_alpha.grad;
  expect_gradient("log_alpha", agent.log_alpha.value, analytic, [&] { return alpha_loss(agent, log_probs, -2.0, false); });
  EXPECT_NEAR(analytic(0, 0), -((-1.0 + 0.5 - 3.0) / 3 - 2.0), 1e-6);
}

// One optimiser step of each loss on a fixed batch (and fixed noise) lowers that loss.
TEST(SacUpdate, EachStepLowersItsOwnLossOnAFixedBatch) {
  SacAgent agent(kImageLayout, 2, small_network(), 0.3, 21);
  Rng rng(4);
  const ReplayBatch batch = random_batch(kImageLayout, 32, rng);
  const nn::Matrix next_noise = random_matrix(2, 32, rng), noise = random_matrix(2, 32, rng);
  nn::Adam critic_opt(agent.critic.parameters(), {1e-3});
  nn::Adam actor_opt(agent.actor.parameters(), {1e-3});
  nn::Adam alpha_opt({nn::NamedParameter{"log_alpha", &agent.log_alpha}}, {1e-2});
  for (int step = 0; step < 3; ++step) {
    critic_opt.zero_grad();
    const double before = critic_loss(agent, batch, next_noise, 0.99, true);
    critic_opt.step();
    EXPECT_LT(critic_loss(agent, batch, next_noise, 0.99, false), before) << "critic step " << step;

    actor_opt.zero_grad();
    nn::RowVector log_probs;
    const double actor_before = actor_loss(agent, batch, noise, true, &log_probs);
    actor_opt.step();
    EXPECT_LT(actor_loss(agent, batch, noise, false), actor_before) << "actor step " << step;

    alpha_opt.zero_grad();
    const double alpha_before = alpha_loss(agent, log_probs, -2.0, true);
    alpha_opt.step();
    EXPECT_LT(alpha_loss(agent, log_probs, -2.0, false), alpha_before) << "alpha step " << step;
  }
}

SacConfig point_mass_config(long long steps) {
  SacConfig c;
  c.total_steps = steps;
  c.steps_per_env = 50;
  c.replay_capacity = 20'000;
  c.batch_size = 64;
  c.learning_starts = 400;
  c.updates_per_step = 1.0;
  c.actor_learning_rate = c.critic_learning_rate = 1e-3;
  c.alpha_learning_rate = 3e-3;
  c.tau = 0.01;
  c.initial_alpha = 0.1;
  c.seed = 7;
  return c;
}

SacNetworkConfig point_mass_network() {
  SacNetworkConfig c;
  c.actor_hidden = {64, 64};
  c.critic_hidden = {64, 64};
  return c;
}

// alpha falls while the policy's entropy is above target and rises while it is below: a target
// far below any entropy the policy has (-20 for two actions) against one far above the maximum a
// tanh-squashed Gaussian on [-1, 1]^2 can reach (2 log 2 ~ 1.39).
TEST(SacUpdate, EntropyTuningMovesAlphaTowardTheTarget) {
  for (const double target : {-20.0, 5.0}) {
    auto envs = make_point_mass_envs(4);
    SacAgent agent(envs->layout(), 2, point_mass_network(), 0.1, 3);
    SacConfig config = point_mass_config(4 * 50 * 2);
    config.learning_starts = 100;
    config.target_entropy = target;
    SacTrainer trainer(*envs, agent, config);
    EXPECT_EQ(trainer.target_entropy(), target);
    IterationStats last;
    for (int i = 0; i < 2; ++i) last = trainer.iterate();
    EXPECT_GT(trainer.updates(), 100);
    ASSERT_TRUE(std::isfinite(last.entropy));
    if (target < 0) {
      EXPECT_GT(last.entropy, target);
      EXPECT_LT(agent.alpha(), 0.1 * 0.8) << "entropy above target: alpha falls";
    } else {
      EXPECT_LT(last.entropy, target);
      EXPECT_GT(agent.alpha(), 0.1 / 0.8) << "entropy below target: alpha rises";
    }
  }
  SacConfig fixed = point_mass_config(4 * 50);
  fixed.autotune_alpha = false;
  auto envs = make_point_mass_envs(4);
  SacAgent agent(envs->layout(), 2, point_mass_network(), 0.1, 3);
  SacTrainer trainer(*envs, agent, fixed);
  trainer.iterate();
  EXPECT_NEAR(agent.alpha(), 0.1, 1e-6) << "autotune off keeps alpha";
}

TEST(ReplayBuffer, QuantisesImagesKeepsFinalObservationsAndFreezesItsPrefix) {
  const ObservationLayout layout{2, 1, 2, 2, 3};
  EXPECT_EQ(ReplayBuffer::bytes_per_transition(layout, 2), 2 * 4 + 4 * (2 * 2 + 2 + 1) + 1);
  EXPECT_EQ(ReplayBuffer::bytes_per_transition({12, 2, 64, 64, 0}, 2), 16493);
  EXPECT_THROW(ReplayBuffer(0, layout, 2), InputError);
  ReplayBuffer buffer(5, layout, 2);
  auto batch_of = [&](float base) {
    ObservationBatch b = ObservationBatch::zeros(layout, 1);
    b.vector << base, base + 1;
    b.image << 0.0f, 0.3f, 0.77f, 1.5f;  // 1.5 is clamped to the range's top
    return b;
  };
  const float action[2] = {0.5f, -0.5f};
  for (int k = 0; k < 2; ++k) buffer.add_one(batch_of(float(k)), 0, action, k, k == 1, batch_of(100.0f + k), 0);
  buffer.freeze();
  EXPECT_EQ(buffer.frozen(), 2);
  for (int k = 2; k < 9; ++k) buffer.add_one(batch_of(float(k)), 0, action, k, false, batch_of(100.0f + k), 0);
  EXPECT_EQ(buffer.size(), 5);
  EXPECT_EQ(buffer.added(), 9);
  const ReplayBatch all = buffer.gather({0, 1, 2, 3, 4});
  // the frozen two survive; the student's three slots hold the newest three (6, 7, 8) FIFO
  EXPECT_EQ(all.rewards(0), 0.0f);
  EXPECT_EQ(all.rewards(1), 1.0f);
  std::vector<float> student = {all.rewards(2), all.rewards(3), all.rewards(4)};
  std::sort(student.begin(), student.end());
  EXPECT_EQ(student, (std::vector<float>{6, 7, 8}));
  EXPECT_EQ(all.frozen_samples, 2);
  EXPECT_EQ(all.terminated(1), 1.0f);
  EXPECT_EQ(all.next_observations.vector(0, 1), 101.0f);
  EXPECT_EQ(all.observations.vector(1, 4), all.rewards(4) + 1);
  const float expected[] = {0.0f, 0.3f, 0.77f, 1.0f};
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(all.observations.image(k, 0), expected[k], 0.5f / 255 + 1e-6) << k;
  EXPECT_EQ(all.observations.privileged.rows(), 0) << "privileged parts are not stored";
  ReplayBuffer full(2, layout, 2);
  for (int k = 0; k < 2; ++k) full.add_one(batch_of(0), 0, action, 0, false, batch_of(0), 0);
  EXPECT_THROW(full.freeze(), InputError);
}

// sac+teacher: the teacher's transitions fill the first slots with the right s', stay there while
// the student's experience cycles through the rest, and the logged teacher share follows T / (T + S).
TEST(SacTeacher, TeacherTransitionsAreFrozenWithTheirNextObservations) {
  auto teacher_envs = make_point_mass_envs(4, 8);  // too short to arrive: truncations
  testing::ScriptedPointMassTeacher teacher;
  const TeacherData data = fill_teacher_buffer(*teacher_envs, teacher, 40, 0.99, 0.95, 9);  // 160 transitions
  ASSERT_FALSE(data.truncated_samples.empty());
  auto envs = make_point_mass_envs(4);
  SacAgent agent(envs->layout(), 2, point_mass_network(), 0.1, 3);
  SacConfig config = point_mass_config(4 * 50 * 3);
  config.replay_capacity = 320;
  config.learning_starts = 0;
  SacTrainer trainer(*envs, agent, config);
  trainer.set_teacher_data(data);
  EXPECT_EQ(trainer.replay().frozen(), 160);
  const ReplayBuffer& replay = trainer.replay();
  std::vector<long> indices(160);
  for (long i = 0; i < 160; ++i) indices[i] = i;
  const ReplayBatch stored = replay.gather(indices);
  for (int i = 0; i < 160; ++i) {
    EXPECT_EQ(stored.rewards(i), data.buffer.rewards[i]);
    EXPECT_EQ(stored.terminated(i), float(data.buffer.terminated[i]));
    if (data.buffer.terminated[i]) continue;
    nn::Matrix expected_next;
    if (data.buffer.truncated[i]) {
      const auto it = std::find(data.truncated_samples.begin(), data.truncated_samples.end(), i);
      expected_next = data.truncated_final_observations.vector.col(it - data.truncated_samples.begin());
    } else if (i + 4 < 160) {
      expected_next = data.buffer.observations.vector.col(i + 4);
    } else {
      expected_next = data.last_observations.vector.col(i % 4);
    }
    EXPECT_EQ((stored.next_observations.vector.col(i) - expected_next).norm(), 0.0f) << i;
  }
  const IterationStats first = trainer.iterate();  // 200 student steps: 160 slots fill, 40 wrap
  EXPECT_GT(first.teacher_sample_fraction, 0.5);
  const IterationStats second = trainer.iterate();
  EXPECT_NEAR(second.teacher_sample_fraction, 0.5, 0.1) << "the student half is full";
  EXPECT_EQ(trainer.replay().frozen(), 160);
  const ReplayBatch after = trainer.replay().gather(indices);
  EXPECT_EQ((after.observations.vector - stored.observations.vector).norm(), 0.0f) << "teacher half untouched";
  TeacherData no_next = data;
  no_next.last_observations = ObservationBatch();
  SacTrainer other(*envs, agent, config);
  EXPECT_THROW(other.set_teacher_data(no_next), InputError);
}

TEST(SacPolicy, RoundTripsThroughACheckpointAsAPolicy) {
  ObservationLayout layout;
  layout.vector_size = 5;
  layout.image_channels = 1;
  layout.image_height = layout.image_width = 8;
  SacNetworkConfig network = small_network();
  network.normalize_observations = true;
  network.encoder.convs = {{4, 4, 2}};
  SacAgent agent(layout, 2, network, 0.3, 5);
  Rng rng(2);
  ObservationBatch obs = ObservationBatch::zeros(layout, 3);
  obs.vector = random_matrix(layout.vector_size, 3, rng);
  obs.image = random_matrix(layout.image_size(), 3, rng, 0.3);
  agent.actor.update_normalizer(random_matrix(layout.vector_size, 20, rng, 2.0));
  nn::CheckpointWriter writer(nn::TrainingMetadata{});
  agent.actor.save_to(writer, "policy");
  writer.add_module("critic", agent.critic);
  const nn::CheckpointReader reader(writer.serialize(), "sac.ckpt");

  const nlohmann::json config = agent.actor.network_config();
  const JsonField field(config, "sac.ckpt", "network");
  const std::unique_ptr<Policy> loaded = policy_from_checkpoint(reader, "policy", layout, 2, field);
  ASSERT_NE(dynamic_cast<const SacActor*>(loaded.get()), nullptr);
  const nn::Matrix a = agent.actor.act_deterministic(obs), b = loaded->act_deterministic(obs);
  EXPECT_EQ((a - b).norm(), 0.0f);
  EXPECT_LE(a.cwiseAbs().maxCoeff(), 1.0f);

  // a module that does not act is refused by name, and so is a policy of another shape
  try {
    policy_from_checkpoint(reader, "critic", layout, 2, field);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("\"critic\" is a SacCritic, not a policy"), std::string::npos) << e.what();
  }
  SacNetworkConfig wider = network;
  wider.actor_hidden = {16};
  const nlohmann::json wider_config = to_json(wider);
  EXPECT_THROW(policy_from_checkpoint(reader, "policy", layout, 2, JsonField(wider_config, "sac.ckpt", "network")),
               InputError);
  EXPECT_THROW(policy_from_checkpoint(reader, "missing", layout, 2, field), InputError);
}

// As in rl_learning_test: a return of R is R metres closed of the 1-2 m start distance (+1 on
// arrival); standing still or random steering scores about 0.
TEST(SacLearning, PointMassReturnRisesClearly) {
  auto envs = make_point_mass_envs(4);
  SacAgent agent(envs->layout(), 2, point_mass_network(), 0.1, 3);
  const double initial = testing::evaluate_deterministic(agent.actor, 24, 1000);
  SacTrainer trainer(*envs, agent, point_mass_config(4 * 50 * 30));
  const std::filesystem::path dir = std::filesystem::path(OFFROAD_TEST_TMP) / "sac";
  TrainingLog log(dir / "sac_point_mass.csv");
  while (trainer.iteration() < trainer.total_iterations()) log.append(trainer.iterate());
  const double final_return = testing::evaluate_deterministic(agent.actor, 24, 1000);
  const IterationStats& last = log.history().back();
  std::printf("sac point mass: deterministic return %.3f -> %.3f, training return %.3f, success %.2f, alpha %.3f, "
              "%lld updates\n",
              initial, final_return, last.episodic_return, last.success_rate, last.alpha, trainer.updates());
  EXPECT_GT(final_return, initial + 1.0);
  EXPECT_GT(final_return, 1.5);
  EXPECT_GT(last.success_rate, 0.5);
  EXPECT_TRUE(std::isfinite(last.q_loss));
  EXPECT_TRUE(std::isnan(last.teacher_sample_fraction)) << "no teacher data";
  EXPECT_EQ(last.env_steps, 4 * 50 * 30);
}

std::vector<nn::Matrix> grads_of(nn::Module& module) {
  std::vector<nn::Matrix> out;
  for (const nn::NamedParameter& p : module.parameters()) out.push_back(p.parameter->grad);
  return out;
}

void expect_close_grads(const std::vector<nn::Matrix>& sharded, const std::vector<nn::Matrix>& one, const char* what) {
  ASSERT_EQ(sharded.size(), one.size());
  for (size_t i = 0; i < one.size(); ++i) {
    const double scale = 1.0 + one[i].cwiseAbs().maxCoeff();
    EXPECT_LE((sharded[i] - one[i]).cwiseAbs().maxCoeff(), 2e-5 * scale) << what << " parameter " << i;
  }
}

TEST(SacShards, TwoShardGradientsEqualTheOneThreadOnesAndRepeatBitForBit) {
  SacAgent agent(kImageLayout, 2, small_network(), 0.3, 13);
  for (nn::NamedParameter& p : agent.target_critic.parameters()) p.parameter->value.array() += 0.05f;
  Rng rng(6);
  const ReplayBatch batch = random_batch(kImageLayout, 11, rng);  // odd: shards of 5 and 6
  const nn::Matrix next_noise = random_matrix(2, 11, rng), noise = random_matrix(2, 11, rng);
  ThreadPool pool(kUpdateShards, ThreadPool::Caller::works);
  SacShards shards(agent, pool, kUpdateShards);

  double q_one = 0, q_sharded = 0;
  agent.critic.zero_grad();
  const double critic_one = critic_loss(agent, batch, next_noise, 0.9, true, &q_one);
  const std::vector<nn::Matrix> critic_grads = grads_of(agent.critic);
  agent.critic.zero_grad();
  const double critic_sharded = shards.critic_loss(batch, next_noise, 0.9, true, &q_sharded);
  EXPECT_NEAR(critic_sharded, critic_one, 1e-6 * (1.0 + std::abs(critic_one)));
  EXPECT_NEAR(q_sharded, q_one, 1e-6 * (1.0 + std::abs(q_one)));
  expect_close_grads(grads_of(agent.critic), critic_grads, "critic");
  const std::vector<nn::Matrix> critic_sharded_grads = grads_of(agent.critic);

  nn::RowVector log_one, log_sharded;
  agent.actor.zero_grad();
  const double actor_one = actor_loss(agent, batch, noise, true, &log_one);
  const std::vector<nn::Matrix> actor_grads = grads_of(agent.actor);
  agent.actor.zero_grad();
  const double actor_sharded = shards.actor_loss(batch, noise, true, &log_sharded);
  EXPECT_NEAR(actor_sharded, actor_one, 1e-6 * (1.0 + std::abs(actor_one)));
  ASSERT_EQ(log_sharded.size(), log_one.size());
  EXPECT_LE((log_sharded - log_one).cwiseAbs().maxCoeff(), 2e-5 * (1.0 + log_one.cwiseAbs().maxCoeff()));
  expect_close_grads(grads_of(agent.actor), actor_grads, "actor");
  for (const nn::Matrix& g : grads_of(agent.critic)) EXPECT_EQ(g.cwiseAbs().maxCoeff(), 0.0f) << "actor_loss clears the critic";

  // Again, after the agent's values moved: the replicas follow, and the result repeats bit for bit.
  std::vector<nn::Matrix> original;
  for (nn::NamedParameter& p : agent.critic.parameters()) original.push_back(p.parameter->value);
  for (nn::NamedParameter& p : agent.critic.parameters()) p.parameter->value.array() *= 1.01f;
  agent.critic.zero_grad();
  critic_loss(agent, batch, next_noise, 0.9, true);
  const std::vector<nn::Matrix> moved = grads_of(agent.critic);
  agent.critic.zero_grad();
  shards.critic_loss(batch, next_noise, 0.9, true);
  expect_close_grads(grads_of(agent.critic), moved, "critic after a change");
  const std::vector<nn::NamedParameter> critic_parameters = agent.critic.parameters();
  for (size_t i = 0; i < critic_parameters.size(); ++i) critic_parameters[i].parameter->value = original[i];
  agent.critic.zero_grad();
  shards.critic_loss(batch, next_noise, 0.9, true);
  const std::vector<nn::Matrix> repeated = grads_of(agent.critic);
  for (size_t i = 0; i < repeated.size(); ++i) EXPECT_EQ(repeated[i], critic_sharded_grads[i]) << "parameter " << i;

  // One sample: shard 0 has no columns, the replica does it all.
  const ReplayBatch one = batch_columns(batch, 3, 1);
  agent.actor.zero_grad();
  const double single = actor_loss(agent, one, noise.middleCols(3, 1), true);
  const std::vector<nn::Matrix> single_grads = grads_of(agent.actor);
  agent.actor.zero_grad();
  EXPECT_NEAR(shards.actor_loss(one, noise.middleCols(3, 1), true), single, 1e-6 * (1.0 + std::abs(single)));
  expect_close_grads(grads_of(agent.actor), single_grads, "actor, one sample");
  for (const nn::Matrix& g : grads_of(agent.critic)) EXPECT_EQ(g.cwiseAbs().maxCoeff(), 0.0f);
}

TEST(SacShards, TwoTrainingsAreBitIdentical) {
  const auto train = [] {
    auto envs = make_point_mass_envs(4);
    SacAgent agent(envs->layout(), 2, point_mass_network(), 0.1, 3);
    SacConfig config = point_mass_config(4 * 50 * 3);
    SacTrainer trainer(*envs, agent, config);
    while (trainer.iteration() < trainer.total_iterations()) trainer.iterate();
    EXPECT_GT(trainer.updates(), 0);
    std::vector<nn::Matrix> values;
    for (nn::Module* m : {static_cast<nn::Module*>(&agent.actor), static_cast<nn::Module*>(&agent.critic)})
      for (const nn::NamedParameter& p : m->parameters()) values.push_back(p.parameter->value);
    values.push_back(agent.log_alpha.value);
    return values;
  };
  const std::vector<nn::Matrix> a = train(), b = train();
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i], b[i]) << "parameter " << i;
}

TEST(SacConfig, OutOfRangeValuesNameTheField) {
  SacConfig c;
  c.tau = 0;
  try {
    validate(c);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("tau"), std::string::npos);
  }
  const nlohmann::json j = to_json(small_network());
  const SacNetworkConfig back = sac_network_config_from_json(JsonField(j, "test", ""));
  EXPECT_EQ(back.actor_hidden, small_network().actor_hidden);
  EXPECT_EQ(back.encoder.features, 5);
  EXPECT_EQ(back.encoder.convs.size(), 1u);
  nlohmann::json bad = j;
  bad["colour"] = 1;
  EXPECT_THROW(sac_network_config_from_json(JsonField(bad, "test", "")), InputError);
}

}  // namespace
}  // namespace offroad::rl
