#include "rl/sac_shards.h"

#include "offroad/error.h"

namespace offroad::rl {

namespace {

ObservationBatch observation_columns(const ObservationBatch& b, Eigen::Index begin, Eigen::Index count) {
  // A part with no columns stored (e.g. the privileged part a replay batch does not keep) stays empty.
  const auto part = [&](const nn::Matrix& m) {
    return m.cols() == 0 ? nn::Matrix(m.rows(), 0) : nn::Matrix(m.middleCols(begin, count));
  };
  ObservationBatch out;
  out.vector = part(b.vector);
  out.image = part(b.image);
  out.privileged = part(b.privileged);
  return out;
}

std::vector<nn::Parameter*> parameter_pointers(nn::Module& module) {
  std::vector<nn::Parameter*> out;
  for (const nn::NamedParameter& p : module.parameters()) out.push_back(p.parameter);
  return out;
}

}  // namespace

ReplayBatch batch_columns(const ReplayBatch& batch, Eigen::Index begin, Eigen::Index count) {
  OFFROAD_CHECK(begin >= 0 && count >= 0 && begin + count <= batch.size(), "replay batch columns out of range");
  ReplayBatch out;
  out.observations = observation_columns(batch.observations, begin, count);
  out.next_observations = observation_columns(batch.next_observations, begin, count);
  out.actions = batch.actions.middleCols(begin, count);
  out.rewards = batch.rewards.segment(begin, count);
  out.terminated = batch.terminated.segment(begin, count);
  return out;
}

SacShards::SacShards(SacAgent& agent, ThreadPool& pool, int shards) : agent_(agent), pool_(pool), shards_(shards) {
  OFFROAD_CHECK(shards >= 1, "sac shards: at least one shard");
  replicas_.reserve(static_cast<size_t>(shards - 1));
  for (int s = 1; s < shards; ++s) replicas_.push_back(agent);
}

void SacShards::prepare(int n) {
  const auto copy = [](nn::Module& from, nn::Module& to) {
    const std::vector<nn::Parameter*> a = parameter_pointers(from), b = parameter_pointers(to);
    for (size_t i = 0; i < a.size(); ++i) b[i]->value = a[i]->value;
  };
  for (SacAgent& replica : replicas_) {
    copy(agent_.actor, replica.actor);
    copy(agent_.critic, replica.critic);
    copy(agent_.target_critic, replica.target_critic);
    replica.log_alpha.value = agent_.log_alpha.value;
  }
  ranges_.clear();
  for (int s = 0; s < shards_; ++s) {
    const Eigen::Index begin = Eigen::Index(n) * s / shards_, end = Eigen::Index(n) * (s + 1) / shards_;
    ranges_.emplace_back(begin, end - begin);
  }
}

template <typename Which, typename Run>
void SacShards::on_shards(const Which& which, bool accumulate, const Run& run) {
  if (accumulate)
    for (SacAgent& replica : replicas_) which(replica).zero_grad();
  pool_.parallel_for(static_cast<size_t>(shards_), [&](size_t s, int) {
    if (ranges_[s].second > 0) run(static_cast<int>(s), agent(static_cast<int>(s)));
  });
  if (!accumulate) return;
  const std::vector<nn::Parameter*> to = parameter_pointers(which(agent_));
  for (SacAgent& replica : replicas_) {
    const std::vector<nn::Parameter*> from = parameter_pointers(which(replica));
    for (size_t i = 0; i < to.size(); ++i) to[i]->grad += from[i]->grad;
  }
}

double SacShards::critic_loss(const ReplayBatch& batch, const nn::Matrix& next_noise, double gamma, bool accumulate,
                              double* q_mean) {
  const int n = batch.size();
  prepare(n);
  std::vector<double> losses(static_cast<size_t>(shards_), 0.0), means(static_cast<size_t>(shards_), 0.0);
  on_shards([](SacAgent& a) -> nn::Module& { return a.critic; }, accumulate, [&](int s, SacAgent& a) {
    const auto [begin, count] = ranges_[static_cast<size_t>(s)];
    losses[static_cast<size_t>(s)] =
        critic_loss_part(a, batch_columns(batch, begin, count), next_noise.middleCols(begin, count), gamma, accumulate,
                         &means[static_cast<size_t>(s)], n);
  });
  double loss = 0.0, mean = 0.0;
  for (int s = 0; s < shards_; ++s) loss += losses[static_cast<size_t>(s)], mean += means[static_cast<size_t>(s)];
  if (q_mean) *q_mean = mean;
  return loss;
}

double SacShards::actor_loss(const ReplayBatch& batch, const nn::Matrix& noise, bool accumulate,
                             nn::RowVector* log_probs) {
  const int n = batch.size();
  prepare(n);
  std::vector<double> losses(static_cast<size_t>(shards_), 0.0);
  std::vector<nn::RowVector> parts(static_cast<size_t>(shards_));
  on_shards([](SacAgent& a) -> nn::Module& { return a.actor; }, accumulate, [&](int s, SacAgent& a) {
    const auto [begin, count] = ranges_[static_cast<size_t>(s)];
    losses[static_cast<size_t>(s)] = actor_loss_part(a, batch_columns(batch, begin, count), noise.middleCols(begin, count),
                                                     accumulate, &parts[static_cast<size_t>(s)], n);
  });
  // actor_loss leaves the critic's gradients zero; shard 0 may have had no columns to do it.
  if (accumulate) agent_.critic.zero_grad();
  double loss = 0.0;
  for (int s = 0; s < shards_; ++s) loss += losses[static_cast<size_t>(s)];
  if (log_probs) {
    log_probs->resize(n);
    for (int s = 0; s < shards_; ++s)
      if (ranges_[static_cast<size_t>(s)].second > 0)
        log_probs->segment(ranges_[static_cast<size_t>(s)].first, ranges_[static_cast<size_t>(s)].second) =
            parts[static_cast<size_t>(s)];
  }
  return loss;
}

}  // namespace offroad::rl
