// GAE, the rollout buffer and the vectorised environment's automatic reset.
#include <gtest/gtest.h>

#include "core/thread_pool.h"
#include "rl/rollout.h"
#include "rl/vec_env.h"
#include "offroad/error.h"

namespace offroad::rl {
namespace {

TEST(Gae, MatchesHandComputationWithTerminationAndTruncation) {
  // Two envs, four steps, time-major. Env 0 terminates at t = 1 and is truncated at t = 2; env 1
  // never ends.
  const double gamma = 0.9, lambda = 0.8;
  const std::vector<float> rewards = {1, 1, 2, 1, 3, 1, 4, 1};
  const std::vector<float> values = {0.5f, 0, 1.0f, 0, 1.5f, 0, 2.0f, 0};
  const std::vector<uint8_t> terminated = {0, 0, 1, 0, 0, 0, 0, 0};
  const std::vector<uint8_t> truncated = {0, 0, 0, 0, 1, 0, 0, 0};
  const std::vector<float> final_values = {0, 0, 0, 0, 10.0f, 0, 0, 0};
  const std::vector<float> last_values = {3.0f, 0.0f};
  const GaeResult gae = compute_gae(4, 2, rewards, values, terminated, truncated, final_values, last_values, gamma, lambda);

  // env 0, by hand:
  //  t=3: delta = 4 + 0.9*3 - 2 = 4.7                          A = 4.7
  //  t=2: truncated, delta = 3 + 0.9*10 - 1.5 = 10.5           A = 10.5 (nothing from t=3)
  //  t=1: terminated, delta = 2 - 1 = 1                        A = 1
  //  t=0: delta = 1 + 0.9*1 - 0.5 = 1.4,  A = 1.4 + 0.72*1   = 2.12
  const double expected0[] = {2.12, 1.0, 10.5, 4.7};
  // env 1: rewards 1, values 0, bootstrap 0: A_t = 1 + 0.72 A_{t+1}.
  const double expected1[] = {2.611648, 2.2384, 1.72, 1.0};
  for (int t = 0; t < 4; ++t) {
    EXPECT_NEAR(gae.advantages[t * 2], expected0[t], 1e-5) << "t=" << t;
    EXPECT_NEAR(gae.returns[t * 2], expected0[t] + values[t * 2], 1e-5) << "t=" << t;
    EXPECT_NEAR(gae.advantages[t * 2 + 1], expected1[t], 1e-5) << "t=" << t;
    EXPECT_NEAR(gae.returns[t * 2 + 1], expected1[t], 1e-5) << "t=" << t;
  }
}

TEST(Gae, LambdaOneGivesDiscountedReturnsAndLambdaZeroTdErrors) {
  const std::vector<float> rewards = {1, 2, 3}, values = {0.3f, 0.2f, 0.1f};
  const std::vector<uint8_t> none = {0, 0, 0};
  const std::vector<float> finals = {0, 0, 0}, last = {5.0f};
  const GaeResult mc = compute_gae(3, 1, rewards, values, none, none, finals, last, 0.5, 1.0);
  EXPECT_NEAR(mc.returns[0], 1 + 0.5 * 2 + 0.25 * 3 + 0.125 * 5, 1e-5);
  const GaeResult td = compute_gae(3, 1, rewards, values, none, none, finals, last, 0.5, 0.0);
  EXPECT_NEAR(td.advantages[1], 2 + 0.5 * 0.1 - 0.2, 1e-6);
  EXPECT_NEAR(td.advantages[2], 3 + 0.5 * 5 - 0.1, 1e-6);
}

// Observation = (episode step, seed tag); truncates after 3 steps; reward = the action.
class CountingEnv : public Env {
 public:
  ObservationLayout layout() const override { return {2, 0, 0, 0, 0}; }
  int action_size() const override { return 1; }
  EnvObservation reset(uint64_t seed) override {
    t_ = 0;
    tag_ = float(seed % 1000);
    return {{0.0f, tag_}, {}, {}};
  }
  EnvStep step(const std::vector<float>& action) override {
    ++t_;
    EnvStep s;
    s.reward = action[0];
    s.truncated = t_ >= 3;
    s.observation = {{float(t_), tag_}, {}, {}};
    return s;
  }

 private:
  int t_ = 0;
  float tag_ = 0;
};

TEST(ThreadedVecEnv, ResetsAutomaticallyAndKeepsTheFinalObservation) {
  ThreadPool pool(2);
  std::vector<std::unique_ptr<Env>> envs;
  for (int i = 0; i < 3; ++i) envs.push_back(std::make_unique<CountingEnv>());
  ThreadedVecEnv vec(std::move(envs), &pool);
  ObservationBatch obs = vec.reset_all(7);
  RolloutBuffer buffer(4, 3, vec.layout(), 1);
  int finished = 0;
  for (int t = 0; t < 4; ++t) {
    nn::Matrix actions = nn::Matrix::Constant(1, 3, float(t + 1));
    VecStep step = vec.step(actions);
    for (int e = 0; e < 3; ++e) {
      EXPECT_FLOAT_EQ(step.rewards[e], t + 1.0);
      EXPECT_EQ(step.truncated[e], t == 2 ? 1 : 0);
      EXPECT_EQ(step.terminated[e], 0);
      if (t == 2) {
        EXPECT_FLOAT_EQ(step.final_observations.vector(0, e), 3.0f);  // the cut-off state
        EXPECT_FLOAT_EQ(step.observations.vector(0, e), 0.0f);        // the new episode's first
        EXPECT_NE(step.observations.vector(1, e), obs.vector(1, e)) << "a new seed for the new episode";
      }
    }
    if (t == 2) {
      ASSERT_EQ(step.finished.size(), 3u);
      for (const EpisodeSummary& s : step.finished) {
        EXPECT_EQ(s.length, 3);
        EXPECT_DOUBLE_EQ(s.episode_return, 1 + 2 + 3);
      }
    }
    finished += static_cast<int>(step.finished.size());
    buffer.add(t, obs, actions, nn::RowVector::Zero(3), nn::RowVector::Zero(3), step, nn::RowVector::Constant(3, 9.0f));
    obs = step.observations;
  }
  EXPECT_EQ(finished, 3);
  for (int e = 0; e < 3; ++e) {
    EXPECT_EQ(buffer.episode_starts[0 * 3 + e], 1);
    EXPECT_EQ(buffer.episode_starts[1 * 3 + e], 0);
    EXPECT_EQ(buffer.episode_starts[3 * 3 + e], 1);
    EXPECT_FLOAT_EQ(buffer.final_values[2 * 3 + e], 9.0f);
    EXPECT_FLOAT_EQ(buffer.final_values[1 * 3 + e], 0.0f) << "only truncated steps keep a final value";
  }
}

TEST(ThreadedVecEnv, RejectsMismatchedEnvironments) {
  class Other : public CountingEnv {
   public:
    ObservationLayout layout() const override { return {3, 0, 0, 0, 0}; }
  };
  std::vector<std::unique_ptr<Env>> envs;
  envs.push_back(std::make_unique<CountingEnv>());
  envs.push_back(std::make_unique<Other>());
  EXPECT_THROW(ThreadedVecEnv vec(std::move(envs), nullptr), InputError);
}

TEST(Minibatches, CoverEveryIndexOnceAndDependOnTheSeed) {
  Rng a(3), b(3), c(4);
  const auto x = shuffled_minibatches(10, 4, a), y = shuffled_minibatches(10, 4, b), z = shuffled_minibatches(10, 4, c);
  ASSERT_EQ(x.size(), 3u);
  EXPECT_EQ(x[2].size(), 2u);
  std::vector<int> seen(10, 0);
  for (const auto& mb : x)
    for (int i : mb) ++seen[i];
  for (int s : seen) EXPECT_EQ(s, 1);
  EXPECT_EQ(x, y);
  EXPECT_NE(x, z);
}

}  // namespace
}  // namespace offroad::rl
