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
  const auto module = [](SacAgent& a, Which which) -> nn::Module& {
    return which == kActor ? static_cast<nn::Module&>(a.actor) : which == kCritic ? a.critic : a.target_critic;
  };
  for (const Which which : {kActor, kCritic, kTargetCritic}) {
    Network& network = networks_[which];
    network.agent = module(agent_, which).parameter_storage();
    for (SacAgent& replica : replicas_) network.replicas.push_back(module(replica, which).parameter_storage());
  }
}

void SacShards::prepare(int n) {
  for (const Network& network : networks_)
    for (const std::vector<nn::Parameter*>& to : network.replicas)
      for (size_t i = 0; i < to.size(); ++i) to[i]->value = network.agent[i]->value;
  for (SacAgent& replica : replicas_) replica.log_alpha.value = agent_.log_alpha.value;
  ranges_.clear();
  for (int s = 0; s < shards_; ++s) {
    const Eigen::Index begin = Eigen::Index(n) * s / shards_, end = Eigen::Index(n) * (s + 1) / shards_;
    ranges_.emplace_back(begin, end - begin);
  }
}

template <typename Run>
void SacShards::on_shards(Which which, bool accumulate, const Run& run) {
  const Network& network = networks_[which];
  if (accumulate)
    for (const std::vector<nn::Parameter*>& parameters : network.replicas)
      for (nn::Parameter* p : parameters) p->grad.setZero();
  pool_.parallel_for(static_cast<size_t>(shards_), [&](size_t s, int) {
    if (ranges_[s].second > 0) run(static_cast<int>(s), agent(static_cast<int>(s)));
  });
  if (!accumulate) return;
  for (const std::vector<nn::Parameter*>& from : network.replicas)
    for (size_t i = 0; i < from.size(); ++i) network.agent[i]->grad += from[i]->grad;
}

double SacShards::critic_loss(const ReplayBatch& batch, const nn::Matrix& next_noise, double gamma, bool accumulate,
                              double* q_mean) {
  const int n = batch.size();
  prepare(n);
  std::vector<double> losses(static_cast<size_t>(shards_), 0.0), means(static_cast<size_t>(shards_), 0.0);
  on_shards(kCritic, accumulate, [&](int s, SacAgent& a) {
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
  on_shards(kActor, accumulate, [&](int s, SacAgent& a) {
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
