#include "rl/rollout.h"

#include <algorithm>
#include <numeric>

#include "offroad/error.h"

namespace offroad::rl {

GaeResult compute_gae(int steps, int envs, const std::vector<float>& rewards, const std::vector<float>& values,
                      const std::vector<uint8_t>& terminated, const std::vector<uint8_t>& truncated,
                      const std::vector<float>& final_values, const std::vector<float>& last_values, double gamma,
                      double lambda) {
  const size_t n = static_cast<size_t>(steps) * envs;
  OFFROAD_CHECK(rewards.size() == n && values.size() == n && terminated.size() == n && truncated.size() == n &&
                    final_values.size() == n,
                "GAE inputs must have steps * envs entries");
  OFFROAD_CHECK(last_values.size() == static_cast<size_t>(envs), "GAE needs one last value per env");
  GaeResult out;
  out.advantages.assign(n, 0.0f);
  out.returns.assign(n, 0.0f);
  for (int e = 0; e < envs; ++e) {
    double next_advantage = 0.0;
    double next_value = last_values[e];
    for (int t = steps - 1; t >= 0; --t) {
      const size_t i = static_cast<size_t>(t) * envs + e;
      double delta, advantage;
      if (terminated[i]) {
        delta = rewards[i] - values[i];
        advantage = delta;
      } else if (truncated[i]) {
        delta = rewards[i] + gamma * final_values[i] - values[i];
        advantage = delta;
      } else {
        delta = rewards[i] + gamma * next_value - values[i];
        advantage = delta + gamma * lambda * next_advantage;
      }
      out.advantages[i] = static_cast<float>(advantage);
      out.returns[i] = static_cast<float>(advantage + values[i]);
      next_advantage = advantage;
      next_value = values[i];
    }
  }
  return out;
}

RolloutBuffer::RolloutBuffer(int steps, int envs, const ObservationLayout& layout, int action_size)
    : steps_(steps), envs_(envs) {
  if (steps < 1 || envs < 1) throw InputError("rollout buffer: steps and envs must be positive");
  const int n = steps * envs;
  observations = ObservationBatch::zeros(layout, n);
  actions = nn::Matrix::Zero(action_size, n);
  log_probs.assign(n, 0.0f);
  values.assign(n, 0.0f);
  rewards.assign(n, 0.0f);
  final_values.assign(n, 0.0f);
  advantages.assign(n, 0.0f);
  returns.assign(n, 0.0f);
  terminated.assign(n, 0);
  truncated.assign(n, 0);
  episode_starts.assign(n, 0);
  next_episode_starts.assign(envs, 1);
}

void RolloutBuffer::add(int t, const ObservationBatch& obs, const nn::Matrix& acts, const nn::RowVector& lp,
                        const nn::RowVector& vals, const VecStep& step, const nn::RowVector& finals) {
  OFFROAD_CHECK(t >= 0 && t < steps_, "rollout step out of range");
  OFFROAD_CHECK(obs.size() == envs_ && acts.cols() == envs_ && lp.cols() == envs_ && vals.cols() == envs_ &&
                    finals.cols() == envs_ && static_cast<int>(step.rewards.size()) == envs_,
                "one column per env expected");
  const int base = t * envs_;
  observations.vector.middleCols(base, envs_) = obs.vector;
  if (observations.image.rows() > 0) observations.image.middleCols(base, envs_) = obs.image;
  if (observations.privileged.rows() > 0) observations.privileged.middleCols(base, envs_) = obs.privileged;
  actions.middleCols(base, envs_) = acts;
  for (int e = 0; e < envs_; ++e) {
    const int i = base + e;
    log_probs[i] = lp(e);
    values[i] = vals(e);
    rewards[i] = static_cast<float>(step.rewards[e]);
    terminated[i] = step.terminated[e];
    truncated[i] = step.truncated[e];
    final_values[i] = step.truncated[e] ? finals(e) : 0.0f;
    episode_starts[i] = next_episode_starts[e];
    next_episode_starts[e] = (step.terminated[e] || step.truncated[e]) ? 1 : 0;
  }
}

void RolloutBuffer::compute_advantages(const nn::RowVector& last_values, double gamma, double lambda) {
  OFFROAD_CHECK(last_values.cols() == envs_, "one last value per env expected");
  std::vector<float> last(last_values.data(), last_values.data() + envs_);
  GaeResult gae = compute_gae(steps_, envs_, rewards, values, terminated, truncated, final_values, last, gamma, lambda);
  advantages = std::move(gae.advantages);
  returns = std::move(gae.returns);
}

Minibatch RolloutBuffer::gather(const std::vector<int>& indices,
                                const std::function<nn::Matrix(const nn::Matrix&)>& transform_vector) const {
  const int n = static_cast<int>(indices.size());
  Minibatch mb;
  mb.observations.vector.resize(observations.vector.rows(), n);
  mb.observations.image.resize(observations.image.rows(), n);
  mb.observations.privileged.resize(observations.privileged.rows(), n);
  mb.actions.resize(actions.rows(), n);
  mb.old_log_probs.resize(n);
  mb.old_values.resize(n);
  mb.advantages.resize(n);
  mb.returns.resize(n);
  for (int k = 0; k < n; ++k) {
    const int i = indices[k];
    OFFROAD_CHECK(i >= 0 && i < size(), "minibatch index out of range");
    mb.observations.vector.col(k) = observations.vector.col(i);
    if (observations.image.rows() > 0) mb.observations.image.col(k) = observations.image.col(i);
    if (observations.privileged.rows() > 0) mb.observations.privileged.col(k) = observations.privileged.col(i);
    mb.actions.col(k) = actions.col(i);
    mb.old_log_probs(k) = log_probs[i];
    mb.old_values(k) = values[i];
    mb.advantages(k) = advantages[i];
    mb.returns(k) = returns[i];
  }
  if (transform_vector) mb.observations.vector = transform_vector(mb.observations.vector);
  return mb;
}

std::vector<std::vector<int>> shuffled_minibatches(int n, int minibatch_size, Rng& rng) {
  OFFROAD_CHECK(minibatch_size > 0, "minibatch size must be positive");
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  // Fisher-Yates with our Rng: std::shuffle's algorithm differs between standard libraries.
  for (int i = n - 1; i > 0; --i) std::swap(order[i], order[rng.below(static_cast<uint64_t>(i) + 1)]);
  std::vector<std::vector<int>> out;
  for (int start = 0; start < n; start += minibatch_size)
    out.emplace_back(order.begin() + start, order.begin() + std::min(n, start + minibatch_size));
  return out;
}

}  // namespace offroad::rl
