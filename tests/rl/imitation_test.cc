// The learned baselines that learn from the teacher: BC, DAgger, PPO+BC and IQL. Their losses
// against their formulas and finite differences, each update lowering its own loss, the teacher
// data's next states, and BC / DAgger recovering a scripted teacher on the point mass.
#include <gtest/gtest.h>

#include <cmath>

#include "../nn/gradient_check.h"
#include "rl/actor_critic_pass.h"
#include "rl/bc.h"
#include "rl/dagger.h"
#include "rl/iql.h"
#include "rl/losses.h"
#include "rl/trainer.h"
#include "offroad/error.h"
#include "rl_point_mass.h"
#include "random_batch.h"
#include "smooth_network.h"

namespace offroad::rl {
namespace {

using nn::testing::expect_gradient;
using nn::testing::random_matrix;
using testing::random_observations;
using testing::smooth_config;
using testing::make_point_mass_envs;
using testing::ScriptedPointMassTeacher;

bool starts_with(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

// ---- BC loss ---------------------------------------------------------------------------------

TEST(BcLoss, ValueIsHalfTheMeanSquaredActionError) {
  ActorCritic policy({3, 0, 0, 0, 0}, 2, smooth_config(), 2);
  Rng rng(1);
  const ObservationBatch obs = random_observations(policy.layout(), 5, rng);
  const nn::Matrix mean = policy.forward(obs.vector, obs.image, nullptr, false).mean;
  nn::Matrix targets = mean;
  targets(0, 0) += 1.0f;   // squared error 1
  targets(1, 3) -= 2.0f;   // squared error 4
  EXPECT_NEAR(bc_loss(policy, obs, targets, 0.0), 0.5 * (1.0 + 4.0) / 5.0, 1e-6);
  EXPECT_NEAR(bc_loss(policy, obs, mean, 0.0), 0.0, 1e-12);
}

TEST(BcLoss, GradientThroughEncoderAndActorMatchesFiniteDifferences) {
  ActorCritic policy({3, 2, 6, 6, 0}, 2, smooth_config(), 11);
  Rng rng(5);
  const ObservationBatch obs = random_observations(policy.layout(), 9, rng);
  const nn::Matrix targets = random_matrix(2, 9, rng, 0.8);
  const double coef = 0.7;
  policy.zero_grad();
  bc_loss(policy, obs, targets, coef);
  auto loss = [&] { return coef * bc_loss(policy, obs, targets, 0.0); };
  for (const nn::NamedParameter& p : policy.parameters()) {
    const nn::Matrix analytic = p.parameter->grad;
    if (starts_with(p.name, "critic.") || starts_with(p.name, "distribution.")) {
      EXPECT_EQ(analytic.cwiseAbs().maxCoeff(), 0.0f) << p.name << ": BC regresses the mean only";
      continue;
    }
    EXPECT_GT(analytic.norm(), 0.0) << p.name;
    expect_gradient(p.name, p.parameter->value, analytic, loss, p.parameter->value.size() > 60 ? 7 : 1);
  }
}

// ---- PPO+BC: the combined loss ---------------------------------------------------------------

TEST(PpoBcLoss, CombinedGradientMatchesFiniteDifferences) {
  ActorCritic policy({3, 2, 6, 6, 0}, 2, smooth_config(), 13);
  Rng rng(6);
  Minibatch student;
  student.observations = random_observations(policy.layout(), 10, rng);
  const ActorCriticOutput out = policy.forward(student.observations.vector, student.observations.image, nullptr);
  student.actions = out.mean + random_matrix(2, 10, rng, 0.5);
  student.old_log_probs = policy.distribution().log_prob(out.mean, student.actions) + random_matrix(1, 10, rng, 0.05);
  student.old_values = out.value;
  student.advantages = random_matrix(1, 10, rng);
  student.returns = out.value + random_matrix(1, 10, rng);
  const ObservationBatch teacher_obs = random_observations(policy.layout(), 7, rng);
  const nn::Matrix teacher_actions = random_matrix(2, 7, rng, 0.8);
  PpoLossConfig ppo;
  ppo.clip = 10.0;  // no sample on a clip kink
  ppo.ent_coef = 0.01;
  const double coef = 0.5;
  policy.zero_grad();
  ppo_loss(policy, student, ppo, true);
  bc_loss(policy, teacher_obs, teacher_actions, coef);
  auto loss = [&] {
    return ppo_loss(policy, student, ppo, false).total + coef * bc_loss(policy, teacher_obs, teacher_actions, 0.0);
  };
  for (const nn::NamedParameter& p : policy.parameters()) {
    const nn::Matrix analytic = p.parameter->grad;
    expect_gradient(p.name, p.parameter->value, analytic, loss, p.parameter->value.size() > 60 ? 7 : 1);
  }
}

// ---- expectile loss --------------------------------------------------------------------------

TEST(ExpectileLoss, IsHalfTheSquaredErrorAtOneHalfAndAsymmetricAbove) {
  nn::RowVector u(4);
  u << 2.0f, -1.0f, 0.5f, -3.0f;
  const double squares = 4.0 + 1.0 + 0.25 + 9.0;
  EXPECT_NEAR(expectile_loss(u, 0.5), 0.5 * squares / 4.0, 1e-6);
  // tau = 0.9: positive residuals weigh 0.9, negative ones 0.1
  EXPECT_NEAR(expectile_loss(u, 0.9), (0.9 * 4.0 + 0.1 * 1.0 + 0.9 * 0.25 + 0.1 * 9.0) / 4.0, 1e-6);
  nn::RowVector grad;
  expectile_loss(u, 0.9, &grad);
  const double expected[] = {2 * 0.9 * 2.0 / 4, 2 * 0.1 * -1.0 / 4, 2 * 0.9 * 0.5 / 4, 2 * 0.1 * -3.0 / 4};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(grad(i), expected[i], 1e-6) << i;
  nn::Matrix x = u;
  auto loss = [&] { return expectile_loss(x, 0.9); };
  expect_gradient("u", x, grad, loss);
  EXPECT_THROW(expectile_loss(u, 1.0), std::logic_error);
}

// ---- teacher data: next states ---------------------------------------------------------------

TeacherData point_mass_teacher_data(int envs, int steps, uint64_t seed, int horizon = 50) {
  auto env = make_point_mass_envs(envs, horizon);
  ScriptedPointMassTeacher teacher;
  return fill_teacher_buffer(*env, teacher, steps, 0.99, 0.95, seed);
}

TEST(TeacherData, NextStatesFollowTheEpisodes) {
  const int envs = 3, steps = 60;
  // a horizon of 12 steps: the nearer goals are reached, the farther ones truncated
  const TeacherData data = point_mass_teacher_data(envs, steps, 4, 12);
  const RolloutBuffer& b = data.buffer;
  ASSERT_EQ(data.last_observations.size(), envs);
  ASSERT_FALSE(data.truncated_samples.empty());
  EXPECT_EQ(static_cast<int>(data.truncated_samples.size()), data.truncated_final_observations.size());
  int followed = 0, truncated = 0, terminated = 0, last = 0;
  for (int i = 0; i < b.size(); ++i) {
    const NextState s = next_state(data, i);
    if (b.terminated[i]) {
      EXPECT_EQ(s.batch, nullptr);
      ++terminated;
    } else if (b.truncated[i]) {
      ASSERT_EQ(s.batch, &data.truncated_final_observations);
      // the final observation is not the next sample's (that one is the reset's)
      if (i + envs < b.size()) {
        EXPECT_NE(s.batch->vector.col(s.column), b.observations.vector.col(i + envs));
      }
      ++truncated;
    } else if (i + envs < b.size()) {
      ASSERT_EQ(s.batch, &b.observations);
      EXPECT_EQ(s.column, i + envs);
      EXPECT_EQ(b.episode_starts[i + envs], 0);
      ++followed;
    } else {
      ASSERT_EQ(s.batch, &data.last_observations);
      EXPECT_EQ(s.column, i % envs);
      ++last;
    }
  }
  EXPECT_GT(followed, 0);
  EXPECT_GT(truncated, 0);
  EXPECT_GT(terminated, 0);
  EXPECT_EQ(last + terminated + truncated + followed, b.size());
  TeacherData old = data;
  old.last_observations = ObservationBatch();
  EXPECT_THROW(next_state(old, 0), InputError);
}

// ---- IQL -------------------------------------------------------------------------------------

IqlConfig small_iql() {
  IqlConfig c;
  c.critic_hidden = {16};
  c.critic_activation = nn::Activation::kTanh;
  c.minibatch_size = 32;
  c.seed = 3;
  return c;
}

std::vector<int> first_indices(int n) {
  std::vector<int> v(n);
  for (int i = 0; i < n; ++i) v[i] = 3 * i + 1;
  return v;
}

/// `updates` steps on the first 24 samples, so that V, Q and the weights are not at their
/// initial symmetric values.
void warm_up(IqlTrainer& iql, int updates) {
  for (int k = 0; k < updates; ++k) iql.update(iql.batch(first_indices(24)));
}

TEST(Iql, EachLossGradientMatchesFiniteDifferences) {
  const TeacherData data = point_mass_teacher_data(4, 32, 7);
  ActorCritic policy({4, 0, 0, 0, 4}, 2, smooth_config(), 5);
  IqlTrainer iql(policy, data, small_iql());
  warm_up(iql, 20);
  const IqlBatch batch = iql.batch(first_indices(24));

  iql.value_network().zero_grad();
  iql.value_loss(batch, true);
  for (const nn::NamedParameter& p : iql.value_network().parameters()) {
    const nn::Matrix analytic = p.parameter->grad;
    EXPECT_GT(analytic.norm(), 0.0) << p.name;
    expect_gradient("V." + p.name, p.parameter->value, analytic, [&] { return iql.value_loss(batch, false); });
  }
  for (int k = 0; k < 2; ++k) {
    iql.q_network(k).zero_grad();
    iql.q_network(1 - k).zero_grad();
    iql.q_loss(batch, true);
    for (const nn::NamedParameter& p : iql.q_network(k).parameters()) {
      const nn::Matrix analytic = p.parameter->grad;
      EXPECT_GT(analytic.norm(), 0.0) << p.name;
      // (a named prefix: GCC 12's -Wrestrict misfires on the inlined "Q" + to_string(...) chain)
      const std::string prefix = k == 0 ? "Q1." : "Q2.";
      expect_gradient(prefix + p.name, p.parameter->value, analytic,
                      [&] { return iql.q_loss(batch, false); });
    }
  }
  policy.zero_grad();
  double mean_weight = 0;
  iql.policy_loss(batch, true, &mean_weight);
  EXPECT_GT(mean_weight, 0.0);
  for (const nn::NamedParameter& p : policy.parameters()) {
    const nn::Matrix analytic = p.parameter->grad;
    if (starts_with(p.name, "critic.")) {
      EXPECT_EQ(analytic.cwiseAbs().maxCoeff(), 0.0f) << p.name << ": the actor-critic's own critic is unused";
      continue;
    }
    EXPECT_GT(analytic.norm(), 0.0) << p.name;
    expect_gradient("pi." + p.name, p.parameter->value, analytic, [&] { return iql.policy_loss(batch, false); });
  }
}

TEST(Iql, PolicyWeightsAreClippedExponentialAdvantages) {
  const TeacherData data = point_mass_teacher_data(2, 16, 8);
  ActorCritic policy({4, 0, 0, 0, 4}, 2, smooth_config(), 5);
  IqlConfig config = small_iql();
  config.temperature = 0.0;  // w = 1: plain log-likelihood
  IqlTrainer iql(policy, data, config);
  const IqlBatch batch = iql.batch(first_indices(8));
  double w = 0;
  const double loss = iql.policy_loss(batch, false, &w);
  EXPECT_NEAR(w, 1.0, 1e-9);
  const nn::Matrix mean = policy.forward(batch.student.vector, batch.student.image, nullptr, false).mean;
  EXPECT_NEAR(loss, -policy.distribution().log_prob(mean, batch.actions).cast<double>().mean(), 1e-5);
  config.temperature = 1e4;  // every positive advantage hits w_max
  config.max_weight = 7.0;
  IqlTrainer hot(policy, data, config);
  hot.policy_loss(batch, false, &w);
  EXPECT_LE(w, 7.0 + 1e-9);
}

TEST(Iql, UpdatesLowerEachLossOnAFixedBatch) {
  const TeacherData data = point_mass_teacher_data(4, 32, 9);
  ActorCritic policy({4, 0, 0, 0, 4}, 2, smooth_config(), 6);
  IqlConfig config = small_iql();
  config.actor_learning_rate = config.critic_learning_rate = 3e-3;
  IqlTrainer iql(policy, data, config);
  const IqlBatch batch = iql.batch(first_indices(32));
  const double v0 = iql.value_loss(batch, false), q0 = iql.q_loss(batch, false), pi0 = iql.policy_loss(batch, false);
  for (int k = 0; k < 30; ++k) iql.update(batch);
  const double v1 = iql.value_loss(batch, false), q1 = iql.q_loss(batch, false), pi1 = iql.policy_loss(batch, false);
  std::printf("iql fixed batch: L_V %.4f -> %.4f, L_Q %.4f -> %.4f, L_pi %.4f -> %.4f\n", v0, v1, q0, q1, pi0, pi1);
  EXPECT_LT(v1, v0);
  EXPECT_LT(q1, q0);
  EXPECT_LT(pi1, pi0);
  // the targets trail the online critics by Polyak averaging: moved, but not all the way
  const nn::Matrix online = iql.q_network(0).parameters()[0].parameter->value;
  const nn::Matrix target = iql.target_q_network(0).parameters()[0].parameter->value;
  EXPECT_GT((online - target).norm(), 0.0);
  IterationStats stats = iql.iterate();
  EXPECT_EQ(stats.teacher_minibatches, config.steps_per_iteration);
  EXPECT_TRUE(std::isfinite(stats.q_loss) && std::isfinite(stats.value_loss) && std::isfinite(stats.policy_loss));
  EXPECT_TRUE(std::isnan(stats.tad_loss));
}

std::vector<nn::Matrix> parameter_values(nn::Module& module) {
  std::vector<nn::Matrix> values;
  for (const nn::NamedParameter& p : module.parameters()) values.push_back(p.parameter->value);
  return values;
}

TEST(Iql, PolicyGradientOnTwoShardsEqualsTheOneThreadOneAndTrainingsRepeatBitForBit) {
  const TeacherData data = point_mass_teacher_data(4, 32, 12);
  ActorCritic policy({4, 0, 0, 0, 4}, 2, smooth_config(), 8);
  IqlTrainer iql(policy, data, small_iql());
  warm_up(iql, 10);
  const IqlBatch batch = iql.batch(first_indices(25));  // odd: shards of 12 and 13
  policy.zero_grad();
  double sharded_weight = 0, serial_weight = 0;
  const double sharded_loss = iql.policy_loss(batch, true, &sharded_weight);
  const std::vector<nn::NamedParameter> parameters = policy.parameters();
  std::vector<nn::Matrix> sharded;
  for (const nn::NamedParameter& p : parameters) sharded.push_back(p.parameter->grad);
  policy.zero_grad();
  SerialPass serial(policy);
  const double serial_loss = iql.policy_loss(serial, batch, true, &serial_weight);
  EXPECT_NEAR(sharded_loss, serial_loss, 1e-6 * (1.0 + std::abs(serial_loss)));
  EXPECT_EQ(sharded_weight, serial_weight);  // the weights are the whole minibatch's, on one thread
  int compared = 0;
  for (size_t i = 0; i < parameters.size(); ++i) {
    const nn::Matrix& one = parameters[i].parameter->grad;
    if (one.cwiseAbs().maxCoeff() == 0.0f) continue;  // the unused critic head
    const double scale = 1.0 + one.cwiseAbs().maxCoeff();
    EXPECT_LE((sharded[i] - one).cwiseAbs().maxCoeff(), 2e-5 * scale) << parameters[i].name;
    ++compared;
  }
  EXPECT_GT(compared, 3);

  // Two trainings from the same seeds: every network bit for bit.
  const auto train = [&](ActorCritic& p) {
    IqlTrainer t(p, data, small_iql());
    for (int i = 0; i < 3; ++i) t.iterate();
    std::vector<nn::Matrix> all = parameter_values(p);
    for (nn::Module* m : {static_cast<nn::Module*>(&t.value_network()), static_cast<nn::Module*>(&t.q_network(0)),
                          static_cast<nn::Module*>(&t.q_network(1))})
      for (const nn::Matrix& v : parameter_values(*m)) all.push_back(v);
    return all;
  };
  ActorCritic first({4, 0, 0, 0, 4}, 2, smooth_config(), 9), second({4, 0, 0, 0, 4}, 2, smooth_config(), 9);
  const std::vector<nn::Matrix> a = train(first), b = train(second);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i], b[i]) << "parameter " << i;
  ActorCritic untrained({4, 0, 0, 0, 4}, 2, smooth_config(), 9);
  EXPECT_NE(parameter_values(first), parameter_values(untrained));  // the trainings did train
}

TEST(Iql, RefusesDataWithoutPrivilegedObservationsOrNextStates) {
  TeacherData data = point_mass_teacher_data(2, 8, 1);
  ActorCritic policy({4, 0, 0, 0, 4}, 2, smooth_config(), 1);
  TeacherData no_next = data;
  no_next.last_observations = ObservationBatch();
  EXPECT_THROW(IqlTrainer(policy, no_next, small_iql()), InputError);
  TeacherData no_privileged = data;
  no_privileged.buffer.observations.privileged.resize(0, no_privileged.buffer.size());
  EXPECT_THROW(IqlTrainer(policy, no_privileged, small_iql()), InputError);
}

// ---- BC and DAgger recover a scripted teacher ------------------------------------------------

// Mean |student mean action - teacher mean action| over fresh teacher-visited states.
double action_error(const ActorCritic& student, TeacherPolicy& teacher, const ObservationBatch& states) {
  const nn::Matrix s = student.forward(student.normalize(states.vector), states.image, nullptr, false).mean;
  return (s - teacher.mean_action(states)).cwiseAbs().cast<double>().mean();
}

TEST(Bc, RecoversTheScriptedTeacher) {
  ScriptedPointMassTeacher teacher;
  const TeacherData data = point_mass_teacher_data(8, 256, 21);
  const TeacherData held_out = point_mass_teacher_data(4, 64, 22);
  ActorCriticConfig net;  // the default MLP
  ActorCritic student({4, 0, 0, 0, 4}, 2, net, 4);
  BcConfig config;
  config.epochs = 25;
  config.minibatch_size = 128;
  config.learning_rate = 1e-3;
  BcTrainer bc(student, data.buffer.observations, data.buffer.actions, config);
  const double error0 = action_error(student, teacher, held_out.buffer.observations);
  const double loss0 = bc.dataset_loss();
  IterationStats first, last;
  for (int e = 0; e < config.epochs; ++e) (e == 0 ? first : last) = bc.iterate();
  const double error1 = action_error(student, teacher, held_out.buffer.observations);
  const double loss1 = bc.dataset_loss();
  const double teacher_return = testing::evaluate_deterministic(student, 24, 1000);
  std::printf("bc point mass: action error %.3f -> %.3f, L_BC %.4f -> %.4f, student return %.3f\n", error0, error1,
              loss0, loss1, teacher_return);
  EXPECT_LT(error1, 0.25 * error0);
  EXPECT_LT(error1, 0.12);
  EXPECT_LT(loss1, loss0);
  EXPECT_LT(last.bc_loss, first.bc_loss);
  EXPECT_EQ(last.teacher_minibatches, 16);  // 2048 samples / 128
  EXPECT_EQ(bc.gradient_steps(), 25 * 16);
  EXPECT_GT(teacher_return, 1.5) << "the cloned student reaches goals";
}

TEST(Dagger, RecoversTheScriptedTeacherOnItsOwnStates) {
  ScriptedPointMassTeacher teacher;
  auto envs = make_point_mass_envs(8);
  const TeacherData held_out = point_mass_teacher_data(4, 64, 23);
  ActorCritic student({4, 0, 0, 0, 4}, 2, ActorCriticConfig{}, 5);
  DaggerConfig config;
  config.iterations = 4;
  config.steps_per_env = 64;
  config.epochs = 8;
  config.minibatch_size = 128;
  config.learning_rate = 1e-3;
  config.seed = 2;
  DaggerTrainer dagger(*envs, student, teacher, config);
  EXPECT_DOUBLE_EQ(dagger.beta(0), 1.0);
  EXPECT_DOUBLE_EQ(dagger.beta(2), 0.25);
  const double error0 = action_error(student, teacher, held_out.buffer.observations);
  std::vector<double> shares;
  IterationStats stats;
  for (int i = 0; i < config.iterations; ++i) {
    stats = dagger.iterate();
    shares.push_back(dagger.last_teacher_share());
    EXPECT_EQ(stats.env_steps, (i + 1) * 8 * 64);
    EXPECT_EQ(dagger.observations().size(), (i + 1) * 8 * 64);
    EXPECT_EQ(dagger.labels().cols(), (i + 1) * 8 * 64);
  }
  const double error1 = action_error(student, teacher, held_out.buffer.observations);
  const double student_return = testing::evaluate_deterministic(student, 24, 1000);
  std::printf("dagger point mass: action error %.3f -> %.3f, teacher shares %.2f %.2f %.2f %.2f, return %.3f\n",
              error0, error1, shares[0], shares[1], shares[2], shares[3], student_return);
  EXPECT_DOUBLE_EQ(shares[0], 1.0);
  EXPECT_NEAR(shares[1], 0.5, 0.08);
  EXPECT_NEAR(shares[3], 0.125, 0.06);
  EXPECT_LT(error1, 0.25 * error0);
  EXPECT_LT(error1, 0.12);
  EXPECT_TRUE(std::isfinite(stats.bc_loss));
  EXPECT_GT(stats.teacher_minibatches, 0);
  EXPECT_GT(student_return, 1.5);
  // the labels are the teacher's on the stored states (its privileged part is the same vector)
  ObservationBatch states = dagger.observations().select({0, 100, 2000});
  states.privileged = states.vector;
  EXPECT_TRUE(teacher.mean_action(states) == dagger.labels()(Eigen::all, std::vector<int>{0, 100, 2000}));
}

TEST(Dagger, RefusesAnEnvWithoutThePrivilegedPart) {
  std::vector<std::unique_ptr<Env>> one;
  struct NoPrivileged : testing::PointMassEnv {
    ObservationLayout layout() const override { return {4, 0, 0, 0, 0}; }
    EnvObservation reset(uint64_t seed) override {
      EnvObservation o = PointMassEnv::reset(seed);
      o.privileged.clear();
      return o;
    }
  };
  one.push_back(std::make_unique<NoPrivileged>());
  ThreadedVecEnv env(std::move(one), nullptr);
  ScriptedPointMassTeacher teacher;
  ActorCritic student({4, 0, 0, 0, 0}, 2, ActorCriticConfig{}, 1);
  EXPECT_THROW(DaggerTrainer(env, student, teacher, DaggerConfig{}), InputError);
}

// ---- PPO+BC in the trainer -------------------------------------------------------------------

TEST(PpoBc, TrainerAddsTheBcTermAndPullsTowardTheTeacher) {
  ScriptedPointMassTeacher teacher;
  const TeacherData held_out = point_mass_teacher_data(4, 64, 31);
  auto error_after = [&](bool with_bc) {
    auto envs = make_point_mass_envs(8);
    ActorCritic policy(envs->layout(), envs->action_size(), ActorCriticConfig{}, 3);
    PpoConfig ppo;
    ppo.steps_per_env = 64;
    ppo.total_steps = 8LL * 64 * 3;
    ppo.minibatch_size = 128;
    ppo.learning_rate = 1e-3;
    ppo.seed = 3;
    PpoTrainer trainer(*envs, policy, ppo);
    if (with_bc) {
      PpoBcConfig config;
      config.bc_coef = 1.0;
      trainer.set_bc_data(point_mass_teacher_data(8, 128, 32), config);
      EXPECT_THROW(trainer.set_teacher_data(point_mass_teacher_data(2, 8, 1), TadpoConfig{}), InputError);
    }
    std::vector<IterationStats> history;
    for (int i = 0; i < 3; ++i) history.push_back(trainer.iterate());
    for (const IterationStats& s : history) {
      EXPECT_TRUE(std::isnan(s.tad_loss));
      if (with_bc) {
        EXPECT_EQ(s.teacher_minibatches, s.student_minibatches) << "one BC minibatch per PPO minibatch";
        EXPECT_TRUE(std::isfinite(s.bc_loss));
      } else {
        EXPECT_EQ(s.teacher_minibatches, 0);
        EXPECT_TRUE(std::isnan(s.bc_loss));
      }
    }
    if (with_bc) {
      EXPECT_LT(history.back().bc_loss, history.front().bc_loss);
    }
    return action_error(policy, teacher, held_out.buffer.observations);
  };
  const double ppo = error_after(false), ppo_bc = error_after(true);
  std::printf("ppo+bc point mass after 3 iterations: action error to the teacher ppo %.3f, ppo+bc %.3f\n", ppo, ppo_bc);
  EXPECT_LT(ppo_bc, 0.8 * ppo);
}

}  // namespace
}  // namespace offroad::rl
