#include "rl/actor_critic_pass.h"

#include "offroad/error.h"

namespace offroad::rl {

ActorCriticOutput SerialPass::forward(const nn::Matrix& vector, const nn::Matrix& image, bool record,
                                      bool with_value) {
  return policy_.forward(vector, image, record ? &tape_ : nullptr, with_value);
}

void SerialPass::backward(const nn::Matrix& grad_mean, const nn::RowVector* grad_value) {
  policy_.backward(grad_mean, grad_value, tape_);
}

ShardedPass::ShardedPass(ActorCritic& policy, ThreadPool& pool, int shards)
    : policy_(policy), pool_(pool), shards_(shards) {
  OFFROAD_CHECK(shards >= 1, "a sharded pass needs at least one shard");
  replicas_.reserve(static_cast<size_t>(shards - 1));
  for (int s = 1; s < shards; ++s) replicas_.push_back(policy);
  policy_parameters_ = policy.parameter_storage();
  for (ActorCritic& replica : replicas_) replica_parameters_.push_back(replica.parameter_storage());
  tapes_.resize(static_cast<size_t>(shards));
  shard_vectors_.resize(static_cast<size_t>(shards));
  shard_images_.resize(static_cast<size_t>(shards));
}

ActorCriticOutput ShardedPass::forward(const nn::Matrix& vector, const nn::Matrix& image, bool record,
                                       bool with_value) {
  const Eigen::Index n = vector.cols();
  OFFROAD_CHECK(image.size() == 0 || image.cols() == n, "image and vector observations must have n columns");
  for (const std::vector<nn::Parameter*>& to : replica_parameters_)
    for (size_t i = 0; i < to.size(); ++i) to[i]->value = policy_parameters_[i]->value;
  ranges_.clear();
  for (int s = 0; s < shards_; ++s) {
    const Eigen::Index begin = n * s / shards_, end = n * (s + 1) / shards_;
    ranges_.emplace_back(begin, end - begin);
  }
  std::vector<ActorCriticOutput> parts(static_cast<size_t>(shards_));
  pool_.parallel_for(static_cast<size_t>(shards_), [&](size_t s, int) {
    const auto [begin, count] = ranges_[s];
    if (count == 0) return;  // a minibatch smaller than the shard count
    nn::Matrix& v = shard_vectors_[s];
    nn::Matrix& im = shard_images_[s];
    v = vector.middleCols(begin, count);
    if (image.size())
      im = image.middleCols(begin, count);
    else
      im.resize(0, 0);
    parts[s] = network(static_cast<int>(s)).forward(v, im, record ? &tapes_[s] : nullptr, with_value);
  });
  ActorCriticOutput out;
  out.mean.resize(policy_.action_size(), n);
  if (with_value) out.value.resize(n);
  for (int s = 0; s < shards_; ++s) {
    const auto [begin, count] = ranges_[static_cast<size_t>(s)];
    if (count == 0) continue;
    out.mean.middleCols(begin, count) = parts[static_cast<size_t>(s)].mean;
    if (with_value) out.value.segment(begin, count) = parts[static_cast<size_t>(s)].value;
  }
  recorded_ = record;
  return out;
}

void ShardedPass::backward(const nn::Matrix& grad_mean, const nn::RowVector* grad_value) {
  OFFROAD_CHECK(recorded_, "backward() needs a recorded forward()");
  const Eigen::Index n = ranges_.back().first + ranges_.back().second;
  OFFROAD_CHECK(grad_mean.cols() == n && (!grad_value || grad_value->cols() == n),
                "one output gradient per sample of the recorded forward expected");
  for (const std::vector<nn::Parameter*>& parameters : replica_parameters_)
    for (nn::Parameter* p : parameters) p->grad.setZero();
  pool_.parallel_for(static_cast<size_t>(shards_), [&](size_t s, int) {
    const auto [begin, count] = ranges_[s];
    if (count == 0) return;
    const nn::Matrix g = grad_mean.middleCols(begin, count);
    nn::RowVector gv;
    if (grad_value) gv = grad_value->segment(begin, count);
    network(static_cast<int>(s)).backward(g, grad_value ? &gv : nullptr, tapes_[s]);
  });
  for (const std::vector<nn::Parameter*>& from : replica_parameters_)
    for (size_t i = 0; i < from.size(); ++i) policy_parameters_[i]->grad += from[i]->grad;
}

}  // namespace offroad::rl
