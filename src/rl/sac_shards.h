// SAC's minibatch losses with their passes on contiguous column shards, as ShardedPass
// (rl/actor_critic_pass.h) runs the actor-critic's: shard 0 on the agent itself, shard s > 0 on a
// replica agent whose values (actor, critic, target critic, log alpha) are copied from the agent at
// every call. SAC's losses are means of per-sample terms with no statistic over the minibatch, so
// each shard computes its columns' part of the whole minibatch's mean (critic_loss_part /
// actor_loss_part with the minibatch's size) into its own networks' gradients; the parts' losses
// and gradients are added into the agent's in shard order, so a run is bit-identical whatever the
// thread scheduling.
#pragma once

#include <utility>
#include <vector>

#include "core/thread_pool.h"
#include "rl/sac.h"

namespace offroad::rl {

/// The columns [begin, begin + count) of a replay batch.
ReplayBatch batch_columns(const ReplayBatch& batch, Eigen::Index begin, Eigen::Index count);

class SacShards {
 public:
  /// `agent` and `pool` must outlive this; `shards` >= 1 (1: the plain functions on the caller's thread).
  SacShards(SacAgent& agent, ThreadPool& pool, int shards);
  SacShards(const SacShards&) = delete;  // it keeps pointers into its own replicas
  SacShards& operator=(const SacShards&) = delete;

  /// critic_loss (rl/sac.h) on the shards: adds dL_Q/dtheta into the agent's critic gradients.
  double critic_loss(const ReplayBatch& batch, const nn::Matrix& next_noise, double gamma, bool accumulate,
                     double* q_mean = nullptr);
  /// actor_loss on the shards: adds dL_pi/dtheta into the agent's actor gradients (its critic's
  /// are left zero, as actor_loss leaves them); `log_probs` gets the whole minibatch's.
  double actor_loss(const ReplayBatch& batch, const nn::Matrix& noise, bool accumulate,
                    nn::RowVector* log_probs = nullptr);

 private:
  SacAgent& agent(int shard) { return shard == 0 ? agent_ : replicas_[static_cast<size_t>(shard - 1)]; }
  /// One network's parameters in the agent and in each replica, listed once at construction.
  struct Network {
    std::vector<nn::Parameter*> agent;
    std::vector<std::vector<nn::Parameter*>> replicas;
  };
  enum Which { kActor = 0, kCritic = 1, kTargetCritic = 2 };
  /// Copies the agent's values into every replica and sets ranges_ for n columns.
  void prepare(int n);
  /// Zeroes the replicas' gradients of one network before, and adds them into the agent's after,
  /// `run` on every shard.
  template <typename Run>
  void on_shards(Which which, bool accumulate, const Run& run);

  SacAgent& agent_;
  ThreadPool& pool_;
  int shards_;
  std::vector<SacAgent> replicas_;
  Network networks_[3];  ///< indexed by Which
  std::vector<std::pair<Eigen::Index, Eigen::Index>> ranges_;  ///< (first column, count) per shard
};

}  // namespace offroad::rl
