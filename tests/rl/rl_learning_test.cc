// PPO and TADPO learn the point-mass task (rl_point_mass.h) within a few seconds.
#include <gtest/gtest.h>

#include <filesystem>

#include "rl/trainer.h"
#include "rl_point_mass.h"

namespace offroad::rl {
namespace {

using testing::evaluate_deterministic;
using testing::make_point_mass_envs;
using testing::ScriptedPointMassTeacher;

PpoConfig toy_config(int iterations) {
  PpoConfig c;
  c.steps_per_env = 64;
  c.total_steps = 8LL * c.steps_per_env * iterations;
  c.minibatch_size = 128;
  c.epochs = 10;
  c.learning_rate = 3e-4;
  c.seed = 5;
  return c;
}

// The reward is the progress towards the goal, so a return of R means the policy closed R metres
// of the 1-2 m initial distance (plus 1 on arrival). A policy that never moves scores 0, random
// steering scores about 0 too (its drift is as likely away as towards the goal).
TEST(PpoLearning, PointMassReturnRisesClearly) {
  auto envs = make_point_mass_envs(8);
  ActorCritic policy(envs->layout(), envs->action_size(), ActorCriticConfig{}, 3);
  const double initial = evaluate_deterministic(policy, 24, 1000);
  PpoTrainer trainer(*envs, policy, toy_config(25));
  const std::filesystem::path dir = std::filesystem::path(OFFROAD_TEST_TMP) / "rl_learning";
  TrainingLog log(dir / "ppo.csv");
  trainer.train(&log, nullptr);
  const double final_return = evaluate_deterministic(policy, 24, 1000);
  const IterationStats& last = log.history().back();
  std::printf("ppo point mass: deterministic return %.3f -> %.3f, training return %.3f, success %.2f\n", initial,
              final_return, last.episodic_return, last.success_rate);
  EXPECT_GT(final_return, initial + 1.0);
  EXPECT_GT(final_return, 1.8);  // reaching the goal: at least the 1 m distance + most of the bonus
  EXPECT_GT(last.success_rate, 0.7);
  EXPECT_LT(log.history().front().success_rate, 0.3);
  EXPECT_EQ(log.history().size(), 25u);
  EXPECT_EQ(last.env_steps, 25 * 8 * 64);
  EXPECT_TRUE(std::isnan(last.tad_loss)) << "PPO has no TAD loss";
  write_learning_curve(log.history(), "ppo point mass", dir / "ppo.png");
  EXPECT_GT(std::filesystem::file_size(dir / "ppo.png"), 1000u);
}

TEST(TadpoLearning, ScriptedTeacherMakesLearningFasterThanPpoAlone) {
  // After 3 iterations (1536 student steps) PPO alone is still half-way; with the teacher buffer
  // the student is close to the teacher. Three fixed training seeds, so one lucky run cannot pass.
  const int iterations = 3;
  auto mean_return_after = [&](bool with_teacher, uint64_t seed) {
    auto envs = make_point_mass_envs(8);
    ActorCritic policy(envs->layout(), envs->action_size(), ActorCriticConfig{}, seed);
    PpoConfig config = toy_config(iterations);
    config.seed = seed;
    PpoTrainer trainer(*envs, policy, config);
    if (with_teacher) {
      auto teacher_envs = make_point_mass_envs(8);
      ScriptedPointMassTeacher teacher;
      TadpoConfig tadpo;
      tadpo.teacher_steps_per_env = 256;
      TeacherData data = fill_teacher_buffer(*teacher_envs, teacher, tadpo.teacher_steps_per_env, 0.99, 0.95, seed);
      EXPECT_GT(data.episodes.size(), 20u);
      int successes = 0;
      for (const EpisodeSummary& e : data.episodes) successes += e.success;
      EXPECT_GT(successes, 0.9 * data.episodes.size()) << "the scripted teacher is good";
      trainer.set_teacher_data(std::move(data), tadpo);
    }
    IterationStats last;
    int teacher_minibatches = 0;
    for (int i = 0; i < iterations; ++i) {
      last = trainer.iterate();
      teacher_minibatches += last.teacher_minibatches;
    }
    if (with_teacher) {
      EXPECT_GT(teacher_minibatches, 0);
      EXPECT_TRUE(std::isfinite(last.tad_loss));
    } else {
      EXPECT_EQ(teacher_minibatches, 0);
    }
    return evaluate_deterministic(policy, 24, 1000);
  };
  double ppo_sum = 0, tadpo_sum = 0;
  for (uint64_t seed : {1, 2, 3}) {
    const double ppo = mean_return_after(false, seed);
    const double tadpo = mean_return_after(true, seed);
    std::printf("seed %d after %d iterations: ppo %.3f, tadpo %.3f\n", int(seed), iterations, ppo, tadpo);
    EXPECT_GT(tadpo, ppo) << "seed " << seed;
    ppo_sum += ppo;
    tadpo_sum += tadpo;
  }
  EXPECT_GT(tadpo_sum / 3, ppo_sum / 3 + 0.4);
}

}  // namespace
}  // namespace offroad::rl
