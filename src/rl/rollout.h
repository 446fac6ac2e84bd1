// On-policy experience: the rollout buffer (steps x envs, stored time-major: sample t * envs + e),
// generalised advantage estimation with terminated / truncated episodes, and minibatches.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "core/random.h"
#include "rl/vec_env.h"

namespace offroad::rl {

/// GAE(gamma, lambda) over a steps x envs rollout (all arrays time-major, index t * envs + e).
///
/// For step t of env e with reward r, value V(s_t) and:
///  - terminated[t]: delta = r - V(s_t), and nothing flows back across the episode end;
///  - truncated[t]: delta = r + gamma * final_values[t] - V(s_t), where final_values[t] is the value
///    of the episode's last observation (the cut-off state), and nothing flows back either;
///  - otherwise: delta = r + gamma * V(s_{t+1}) - V(s_t), with V(s_steps) = last_values[e];
/// A_t = delta + gamma * lambda * A_{t+1} (the second term dropped at an episode end), and the
/// lambda-return is A_t + V(s_t).
struct GaeResult {
  std::vector<float> advantages;
  std::vector<float> returns;
};
GaeResult compute_gae(int steps, int envs, const std::vector<float>& rewards, const std::vector<float>& values,
                      const std::vector<uint8_t>& terminated, const std::vector<uint8_t>& truncated,
                      const std::vector<float>& final_values, const std::vector<float>& last_values, double gamma,
                      double lambda);

/// A set of samples the losses consume. `observations.vector` is what the network takes (already
/// normalised); `old_log_probs` / `old_values` come from the policy that acted (for teacher data:
/// log mu(a | s_teacher) and the teacher's value).
struct Minibatch {
  ObservationBatch observations;
  nn::Matrix actions;          ///< action_size x n
  nn::RowVector old_log_probs;
  nn::RowVector old_values;
  nn::RowVector advantages;
  nn::RowVector returns;
  int size() const { return static_cast<int>(actions.cols()); }
};

/// A rollout of `steps` x `envs` transitions.
class RolloutBuffer {
 public:
  RolloutBuffer(int steps, int envs, const ObservationLayout& layout, int action_size);
  int steps() const { return steps_; }
  int envs() const { return envs_; }
  int size() const { return steps_ * envs_; }

  /// Stores step t of every env: the observations acted on, the actions, their log-probs and values
  /// under the acting policy, what the envs returned, and the value of each truncated episode's
  /// final observation (`final_values`, entries for other envs ignored).
  void add(int t, const ObservationBatch& observations, const nn::Matrix& actions, const nn::RowVector& log_probs,
           const nn::RowVector& values, const VecStep& step, const nn::RowVector& final_values);
  /// Runs GAE with the values of the observations after the last step.
  void compute_advantages(const nn::RowVector& last_values, double gamma, double lambda);

  /// The samples at `indices`. `transform_vector`, if given, maps the stored vector observations
  /// (e.g. normalises raw ones with the student's current statistics).
  Minibatch gather(const std::vector<int>& indices,
                   const std::function<nn::Matrix(const nn::Matrix&)>& transform_vector = {}) const;

  ObservationBatch observations;  ///< size() columns
  nn::Matrix actions;
  std::vector<float> log_probs, values, rewards, final_values, advantages, returns;
  std::vector<uint8_t> terminated, truncated;
  /// 1 where the observation is the first of an episode (the step after an end, or the first of an
  /// env's very first rollout); carried across rollouts through `next_episode_starts`.
  std::vector<uint8_t> episode_starts;
  std::vector<uint8_t> next_episode_starts;

 private:
  int steps_, envs_;
};

/// The indices 0..n-1 shuffled with `rng` and cut into minibatches of `minibatch_size` (the last
/// one holds the remainder, if any).
std::vector<std::vector<int>> shuffled_minibatches(int n, int minibatch_size, Rng& rng);

}  // namespace offroad::rl
