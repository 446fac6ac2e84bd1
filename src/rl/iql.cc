#include "rl/iql.h"

#include <algorithm>
#include <cmath>

#include "rl/losses.h"
#include "offroad/error.h"

namespace offroad::rl {

namespace {

const ObservationBatch& checked_observations(const TeacherData& data) {
  const ObservationBatch& obs = data.buffer.observations;
  if (obs.privileged.rows() == 0 || obs.privileged.cols() != obs.size())
    throw InputError("iql: the teacher data has no privileged observations for the critics");
  if (obs.size() == 0) throw InputError("iql: the teacher data is empty");
  next_state(data, 0);  // throws if the data has no next states
  return obs;
}

nn::Sequential make_q(const IqlConfig& c, int privileged, int actions, const char* name) {
  Rng rng(derive_seed(c.seed, {hash_name(name)}));
  return nn::make_mlp(privileged + actions, c.critic_hidden, 1, c.critic_activation, rng, 1.0);
}

nn::Sequential make_v(const IqlConfig& c, int privileged) {
  Rng rng(derive_seed(c.seed, {hash_name("iql-value")}));
  return nn::make_value_head(privileged, c.critic_hidden, c.critic_activation, rng);
}

}  // namespace

void validate(const IqlConfig& c) {
  const auto require = [](bool ok, const std::string& what) {
    if (!ok) throw InputError("iql config: " + what);
  };
  require(c.gradient_steps > 0, "gradient_steps " + std::to_string(c.gradient_steps) + " must be positive");
  require(c.steps_per_iteration > 0, "steps_per_iteration must be positive");
  require(c.minibatch_size > 0, "minibatch_size must be positive");
  require(c.gamma > 0 && c.gamma <= 1, "gamma " + std::to_string(c.gamma) + " must be in (0, 1]");
  require(c.expectile > 0 && c.expectile < 1, "expectile " + std::to_string(c.expectile) + " must be in (0, 1)");
  require(c.temperature >= 0 && std::isfinite(c.temperature), "temperature must be >= 0");
  require(c.max_weight > 0, "max_weight must be positive");
  require(c.polyak > 0 && c.polyak <= 1, "polyak " + std::to_string(c.polyak) + " must be in (0, 1]");
  require(c.actor_learning_rate > 0 && c.critic_learning_rate > 0, "learning rates must be positive");
  require(!c.critic_hidden.empty(), "critic_hidden must list at least one layer");
}

nlohmann::json to_json(const IqlConfig& c) {
  return {{"gradient_steps", c.gradient_steps},
          {"steps_per_iteration", c.steps_per_iteration},
          {"minibatch_size", c.minibatch_size},
          {"gamma", c.gamma},
          {"expectile", c.expectile},
          {"temperature", c.temperature},
          {"max_weight", c.max_weight},
          {"polyak", c.polyak},
          {"actor_learning_rate", c.actor_learning_rate},
          {"critic_learning_rate", c.critic_learning_rate},
          {"critic_hidden", c.critic_hidden},
          {"critic_activation", nn::activation_name(c.critic_activation)},
          {"seed", c.seed}};
}

IqlTrainer::IqlTrainer(ActorCritic& policy, const TeacherData& data, const IqlConfig& config)
    : policy_(policy),
      data_(data),
      config_(config),
      critic_normalizer_(std::max(1, static_cast<int>(checked_observations(data).privileged.rows()))),
      q1_(make_q(config, critic_normalizer_.size(), policy.action_size(), "iql-q1")),
      q2_(make_q(config, critic_normalizer_.size(), policy.action_size(), "iql-q2")),
      q1_target_(q1_),
      q2_target_(q2_),
      value_(make_v(config, critic_normalizer_.size())),
      policy_optimizer_(policy.parameters(), nn::AdamConfig{config.actor_learning_rate}),
      q_optimizer_(nn::collect_parameters({{"q1", &q1_}, {"q2", &q2_}}), nn::AdamConfig{config.critic_learning_rate}),
      value_optimizer_(value_.parameters(), nn::AdamConfig{config.critic_learning_rate}),
      pool_(kUpdateShards, ThreadPool::Caller::works),
      pass_(policy, pool_, kUpdateShards),
      minibatch_rng_(derive_seed(config.seed, {hash_name("iql-minibatches")})) {
  validate(config);
  const ObservationBatch& obs = data.buffer.observations;
  if (obs.vector.rows() != policy.layout().vector_size || obs.image.rows() != policy.layout().image_size() ||
      data.buffer.actions.rows() != policy.action_size())
    throw InputError("iql: the teacher data's student observations do not match the policy's layout");
  policy_.update_normalizer(obs.vector);
  critic_normalizer_.update(obs.privileged);
  start_ = std::chrono::steady_clock::now();
}

long long IqlTrainer::total_iterations() const {
  return (config_.gradient_steps + config_.steps_per_iteration - 1) / config_.steps_per_iteration;
}

IqlBatch IqlTrainer::batch(const std::vector<int>& indices) const {
  const RolloutBuffer& buffer = data_.buffer;
  const int n = static_cast<int>(indices.size());
  IqlBatch b;
  b.student = buffer.observations.select(indices);
  b.student.vector = policy_.normalize(b.student.vector);
  const nn::Matrix privileged = std::move(b.student.privileged);
  b.student.privileged = nn::Matrix();
  nn::Matrix next = nn::Matrix::Zero(privileged.rows(), n);
  b.actions.resize(buffer.actions.rows(), n);
  b.rewards.resize(n);
  b.dones.resize(n);
  for (int k = 0; k < n; ++k) {
    const int i = indices[k];
    const NextState s = next_state(data_, i);
    if (s.batch) next.col(k) = s.batch->privileged.col(s.column);
    b.dones(k) = s.batch ? 0.0f : 1.0f;
    b.rewards(k) = buffer.rewards[i];
    b.actions.col(k) = buffer.actions.col(i);
  }
  b.critic_input = critic_normalizer_.normalize(privileged);
  b.next_critic_input = critic_normalizer_.normalize(next);
  b.executed = b.actions.cwiseMax(-1.0f).cwiseMin(1.0f);
  return b;
}

nn::Matrix IqlTrainer::q_input(const nn::Matrix& critic_input, const nn::Matrix& actions) const {
  nn::Matrix x(critic_input.rows() + actions.rows(), critic_input.cols());
  x.topRows(critic_input.rows()) = critic_input;
  x.bottomRows(actions.rows()) = actions;
  return x;
}

nn::RowVector IqlTrainer::target_q(const IqlBatch& b) const {
  const nn::Matrix x = q_input(b.critic_input, b.executed);
  return q1_target_.forward(x).cwiseMin(q2_target_.forward(x));
}

double IqlTrainer::value_loss(const IqlBatch& b, bool accumulate) {
  nn::Tape tape;
  const nn::RowVector v = value_.forward(b.critic_input, accumulate ? &tape : nullptr);
  const nn::RowVector u = target_q(b) - v;
  nn::RowVector grad_u;
  const double loss = expectile_loss(u, config_.expectile, &grad_u);
  // u = Qtarg - V, so dL/dV = -dL/du
  if (accumulate) value_.backward_to_parameters(-grad_u, tape);
  return loss;
}

double IqlTrainer::q_loss(const IqlBatch& b, bool accumulate) {
  const int n = b.size();
  const nn::RowVector next_value = value_.forward(b.next_critic_input);
  const nn::RowVector y =
      b.rewards.array() + float(config_.gamma) * (1.0f - b.dones.array()) * next_value.array();
  const nn::Matrix x = q_input(b.critic_input, b.executed);
  double loss = 0.0;
  for (nn::Sequential* q : {&q1_, &q2_}) {
    nn::Tape tape;
    const nn::RowVector residual = q->forward(x, accumulate ? &tape : nullptr) - y;
    loss += 0.5 * residual.cast<double>().squaredNorm() / n;
    // d(0.5 mean(residual^2)) / dQ = residual / n
    if (accumulate) q->backward_to_parameters(residual / float(n), tape);
  }
  return loss;
}

double IqlTrainer::policy_loss(const IqlBatch& b, bool accumulate, double* mean_weight) {
  return policy_loss(pass_, b, accumulate, mean_weight);
}

double IqlTrainer::policy_loss(ActorCriticPass& pass, const IqlBatch& b, bool accumulate, double* mean_weight) {
  OFFROAD_CHECK(&pass.policy() == &policy_, "iql: the pass must run the trainer's policy");
  const int n = b.size();
  const nn::RowVector advantage = target_q(b) - value_.forward(b.critic_input);
  nn::RowVector weight(n);
  for (int i = 0; i < n; ++i)
    weight(i) = static_cast<float>(std::min(std::exp(config_.temperature * advantage(i)), config_.max_weight));
  // The whole minibatch's weights and loss; only the policy's passes run on the shards.
  const nn::Matrix mean = pass.forward(b.student.vector, b.student.image, accumulate, false).mean;
  const nn::RowVector log_prob = policy_.distribution().log_prob(mean, b.actions);
  const double loss = -(weight.cast<double>().array() * log_prob.cast<double>().array()).sum() / n;
  if (mean_weight) *mean_weight = weight.cast<double>().mean();
  if (accumulate) {
    const nn::RowVector grad_log_prob = -weight / float(n);
    const nn::Matrix grad_mean = policy_.distribution().log_prob_backward(mean, b.actions, grad_log_prob);
    pass.backward(grad_mean, nullptr);
  }
  return loss;
}

IqlLosses IqlTrainer::update(const IqlBatch& b) {
  IqlLosses losses;
  value_optimizer_.zero_grad();
  losses.value = value_loss(b, true);
  value_optimizer_.step();

  policy_optimizer_.zero_grad();
  losses.policy = policy_loss(b, true, &losses.mean_weight);
  policy_optimizer_.step();

  q_optimizer_.zero_grad();
  losses.q = q_loss(b, true);
  q_optimizer_.step();

  nn::polyak_update(q1_, q1_target_, config_.polyak);
  nn::polyak_update(q2_, q2_target_, config_.polyak);
  ++gradient_steps_;
  return losses;
}

IterationStats IqlTrainer::iterate() {
  const int n = data_.buffer.size();
  const int steps = static_cast<int>(
      std::min<long long>(config_.steps_per_iteration, config_.gradient_steps - gradient_steps_));
  double value = 0, q = 0, policy = 0;
  std::vector<int> indices(std::min(config_.minibatch_size, n));
  for (int s = 0; s < steps; ++s) {
    for (int& i : indices) i = static_cast<int>(minibatch_rng_.below(static_cast<uint64_t>(n)));
    const IqlLosses l = update(batch(indices));
    value += l.value;
    q += l.q;
    policy += l.policy;
  }
  ++iteration_;
  IterationStats stats = blank_iteration_stats();
  stats.iteration = iteration_;
  stats.env_steps = n;
  if (steps > 0) {
    stats.value_loss = value / steps;
    stats.q_loss = q / steps;
    stats.policy_loss = policy / steps;
  }
  stats.entropy = policy_.distribution().entropy();
  stats.learning_rate = config_.actor_learning_rate;
  stats.teacher_minibatches = steps;
  stats.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  return stats;
}

}  // namespace offroad::rl
