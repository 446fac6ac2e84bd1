#include "rl/sac.h"

#include <algorithm>
#include <cmath>

#include "rl/actor_critic.h"
#include "rl/actor_critic_pass.h"
#include "rl/sac_shards.h"
#include "rl/squashed_policy.h"
#include "offroad/error.h"

namespace offroad::rl {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void require(bool ok, const std::string& what) {
  if (!ok) throw InputError("sac config: " + what);
}

nn::Matrix standard_normal(int rows, int cols, Rng& rng) {
  nn::Matrix m(rows, cols);
  for (int j = 0; j < cols; ++j)
    for (int i = 0; i < rows; ++i) m(i, j) = static_cast<float>(rng.normal());
  return m;
}

nn::CnnEncoderConfig encoder_for(const ObservationLayout& layout, const nn::CnnEncoderConfig& config) {
  nn::CnnEncoderConfig encoder = config;
  encoder.channels = layout.image_channels;
  encoder.height = layout.image_height;
  encoder.width = layout.image_width;
  return encoder;
}

void check_layout(const ObservationLayout& layout, int action_size) {
  if (action_size < 1) throw InputError("sac: action size must be positive");
  if (layout.vector_size < 0 || layout.image_size() < 0) throw InputError("sac: negative observation size");
  if (layout.vector_size == 0 && !layout.has_image())
    throw InputError("sac: the observation has neither a vector nor an image part");
}

}  // namespace

// ---- configuration ---------------------------------------------------------------------------

nlohmann::json to_json(const SacNetworkConfig& c) {
  ActorCriticConfig encoder_holder;  // one JSON form for encoders across the learners
  encoder_holder.encoder = c.encoder;
  return {{"actor_hidden", c.actor_hidden},
          {"critic_hidden", c.critic_hidden},
          {"activation", nn::activation_name(c.activation)},
          {"log_std_min", c.log_std_min},
          {"log_std_max", c.log_std_max},
          {"normalize_observations", c.normalize_observations},
          {"encoder", to_json(encoder_holder)["encoder"]}};
}

SacNetworkConfig sac_network_config_from_json(const JsonField& field) {
  field.expect_only({"actor_hidden", "critic_hidden", "activation", "log_std_min", "log_std_max",
                     "normalize_observations", "encoder"});
  SacNetworkConfig c;
  if (field.has("actor_hidden")) c.actor_hidden = layer_sizes_from(field["actor_hidden"]);
  if (field.has("critic_hidden")) c.critic_hidden = layer_sizes_from(field["critic_hidden"]);
  if (field.has("activation"))
    c.activation = nn::parse_activation(field["activation"].string(), field.path() + ".activation");
  c.log_std_min = field.number_or("log_std_min", c.log_std_min, -30.0, 10.0);
  c.log_std_max = field.number_or("log_std_max", c.log_std_max, -30.0, 10.0);
  if (!(c.log_std_max > c.log_std_min)) field.fail("log_std_max must exceed log_std_min");
  c.normalize_observations = field.boolean_or("normalize_observations", c.normalize_observations);
  if (field.has("encoder")) {
    const nlohmann::json holder = {{"encoder", field["encoder"].raw()}};
    c.encoder = actor_critic_config_from_json(JsonField(holder, field.file(), field.path())).encoder;
  }
  return c;
}

void validate(const SacConfig& c) {
  require(c.total_steps > 0, "total_steps " + std::to_string(c.total_steps) + " must be positive");
  require(c.steps_per_env > 0, "steps_per_env " + std::to_string(c.steps_per_env) + " must be positive");
  require(c.replay_capacity > 1, "replay_capacity " + std::to_string(c.replay_capacity) + " must be at least 2");
  require(c.batch_size > 0, "batch_size " + std::to_string(c.batch_size) + " must be positive");
  require(c.learning_starts >= 0, "learning_starts must be >= 0");
  require(c.updates_per_step > 0 && std::isfinite(c.updates_per_step), "updates_per_step must be positive");
  require(c.gamma > 0 && c.gamma <= 1, "gamma " + std::to_string(c.gamma) + " must be in (0, 1]");
  require(c.tau > 0 && c.tau <= 1, "tau " + std::to_string(c.tau) + " must be in (0, 1]");
  require(c.actor_learning_rate > 0 && c.critic_learning_rate > 0 && c.alpha_learning_rate > 0,
          "learning rates must be positive");
  require(c.initial_alpha > 0 && std::isfinite(c.initial_alpha), "initial_alpha must be positive");
  require(std::isnan(c.target_entropy) || std::isfinite(c.target_entropy), "target_entropy must be finite or NaN");
  require(c.max_grad_norm >= 0, "max_grad_norm must be >= 0");
  require(c.teacher_fraction > 0 && c.teacher_fraction < 1, "teacher_fraction must be in (0, 1)");
  require(c.stats_window > 0, "stats_window must be positive");
}

nlohmann::json to_json(const SacConfig& c) {
  return {{"total_steps", c.total_steps},
          {"steps_per_env", c.steps_per_env},
          {"replay_capacity", c.replay_capacity},
          {"batch_size", c.batch_size},
          {"learning_starts", c.learning_starts},
          {"updates_per_step", c.updates_per_step},
          {"gamma", c.gamma},
          {"tau", c.tau},
          {"actor_learning_rate", c.actor_learning_rate},
          {"critic_learning_rate", c.critic_learning_rate},
          {"alpha_learning_rate", c.alpha_learning_rate},
          {"initial_alpha", c.initial_alpha},
          {"autotune_alpha", c.autotune_alpha},
          {"target_entropy", std::isnan(c.target_entropy) ? nlohmann::json("-action_size") : nlohmann::json(c.target_entropy)},
          {"max_grad_norm", c.max_grad_norm},
          {"teacher_fraction", c.teacher_fraction},
          {"image_range", {c.image_range.low, c.image_range.high}},
          {"seed", c.seed}};
}

// ---- networks --------------------------------------------------------------------------------

SacActor::SacActor(const ObservationLayout& layout, int action_size, const SacNetworkConfig& config, uint64_t seed)
    : layout_(layout), action_size_(action_size), config_(config), normalizer_(std::max(layout.vector_size, 1)) {
  check_layout(layout, action_size);
  if (!(config.log_std_max > config.log_std_min)) throw InputError("sac: log_std_max must exceed log_std_min");
  Rng rng(derive_seed(seed, {hash_name("sac-actor")}));
  int features = layout.vector_size;
  if (layout.has_image()) {
    config_.encoder = encoder_for(layout, config.encoder);
    encoder_ = nn::make_cnn_encoder(config_.encoder, rng);
    features += config_.encoder.features;
  }
  // Small last-layer gain: the first policy is a near-zero mean with the middle of the log-std range.
  trunk_ = nn::make_mlp(features, config.actor_hidden, 2 * action_size, config.activation, rng, 0.01);
}

nn::Matrix SacActor::normalize(const nn::Matrix& raw_vector) const {
  OFFROAD_CHECK(raw_vector.rows() == layout_.vector_size, "vector observation has the wrong size");
  return normalized_vector(normalizer_, config_.normalize_observations, raw_vector);
}

void SacActor::update_normalizer(const nn::Matrix& raw_vector) {
  update_vector_normalizer(normalizer_, config_.normalize_observations, raw_vector);
}

SacActor::Output SacActor::forward(const nn::Matrix& vector, const nn::Matrix& image, SacActorTape* tape) const {
  const nn::Matrix x = observation_features(layout_, encoder_, vector, image, tape ? &tape->encoder : nullptr);
  const nn::Matrix out = trunk_.forward(x, tape ? &tape->trunk : nullptr);
  const int a = action_size_;
  Output o;
  o.mean = out.topRows(a);
  const nn::Matrix raw = out.bottomRows(a);
  o.log_std = bounded_log_std(raw, config_.log_std_min, config_.log_std_max);
  if (tape) tape->raw_log_std = raw;
  return o;
}

void SacActor::backward(const nn::Matrix& grad_mean, const nn::Matrix& grad_log_std, const SacActorTape& tape) {
  const int a = action_size_;
  OFFROAD_CHECK(grad_mean.rows() == a && grad_log_std.rows() == a && grad_mean.cols() == grad_log_std.cols(),
                "sac actor: gradient shapes");
  nn::Matrix grad_out(2 * a, grad_mean.cols());
  grad_out.topRows(a) = grad_mean;
  grad_out.bottomRows(a) = bounded_log_std_backward(tape.raw_log_std, grad_log_std, config_.log_std_min, config_.log_std_max);
  const nn::Matrix grad_x = trunk_.backward(grad_out, tape.trunk);
  if (encoder_) {
    const int encoded = static_cast<int>(grad_x.rows()) - layout_.vector_size;
    encoder_->backward_to_parameters(grad_x.bottomRows(encoded), tape.encoder);
  }
}

nn::Matrix SacActor::act_deterministic(const ObservationBatch& raw) const {
  return nn::tanh_gaussian::deterministic_action(forward(normalize(raw.vector), raw.image, nullptr).mean);
}

nlohmann::json SacActor::describe() const {
  nlohmann::json j = {{"type", "SacActor"},
                      {"vector_size", layout_.vector_size},
                      {"image", {layout_.image_channels, layout_.image_height, layout_.image_width}},
                      {"action_size", action_size_},
                      {"log_std_range", {config_.log_std_min, config_.log_std_max}},
                      {"trunk", trunk_.describe()}};
  if (encoder_) j["encoder"] = encoder_->describe();
  return j;
}

void SacActor::visit_parameters(const std::string& prefix,
                                const std::function<void(const std::string&, nn::Parameter&)>& visit) {
  if (encoder_) encoder_->visit_parameters(prefix + "encoder.", visit);
  trunk_.visit_parameters(prefix + "trunk.", visit);
}

SacCritic::SacCritic(const ObservationLayout& layout, int action_size, const SacNetworkConfig& config, uint64_t seed)
    : layout_(layout), action_size_(action_size) {
  check_layout(layout, action_size);
  Rng rng(derive_seed(seed, {hash_name("sac-critic")}));
  int features = layout.vector_size;
  if (layout.has_image()) {
    const nn::CnnEncoderConfig encoder = encoder_for(layout, config.encoder);
    encoder_ = nn::make_cnn_encoder(encoder, rng);
    features += encoder.features;
  }
  q1_ = nn::make_value_head(features + action_size, config.critic_hidden, config.activation, rng);
  q2_ = nn::make_value_head(features + action_size, config.critic_hidden, config.activation, rng);
}

nn::Matrix SacCritic::features(const nn::Matrix& vector, const nn::Matrix& image, SacCriticTape* tape) const {
  if (tape) tape->has_encoder_tape = encoder_.has_value();
  return observation_features(layout_, encoder_, vector, image, tape ? &tape->encoder : nullptr);
}

SacCritic::Output SacCritic::heads(const nn::Matrix& features, const nn::Matrix& actions, SacCriticTape* tape) const {
  OFFROAD_CHECK(actions.rows() == action_size_ && actions.cols() == features.cols(), "sac critic: action shape");
  const nn::Matrix x = stack_rows(features, actions);
  Output o;
  o.q1 = q1_.forward(x, tape ? &tape->q1 : nullptr);
  o.q2 = q2_.forward(x, tape ? &tape->q2 : nullptr);
  return o;
}

nn::Matrix SacCritic::backward(const nn::RowVector& grad_q1, const nn::RowVector& grad_q2, const SacCriticTape& tape) {
  const nn::Matrix grad_x = q1_.backward(grad_q1, tape.q1) + q2_.backward(grad_q2, tape.q2);
  const int features = static_cast<int>(grad_x.rows()) - action_size_;
  if (encoder_ && tape.has_encoder_tape) {
    const int encoded = features - layout_.vector_size;
    encoder_->backward_to_parameters(grad_x.middleRows(layout_.vector_size, encoded), tape.encoder);
  }
  return grad_x.bottomRows(action_size_);
}

nlohmann::json SacCritic::describe() const {
  nlohmann::json j = {{"type", "SacCritic"},
                      {"vector_size", layout_.vector_size},
                      {"image", {layout_.image_channels, layout_.image_height, layout_.image_width}},
                      {"action_size", action_size_},
                      {"q1", q1_.describe()},
                      {"q2", q2_.describe()}};
  if (encoder_) j["encoder"] = encoder_->describe();
  return j;
}

void SacCritic::visit_parameters(const std::string& prefix,
                                 const std::function<void(const std::string&, nn::Parameter&)>& visit) {
  if (encoder_) encoder_->visit_parameters(prefix + "encoder.", visit);
  q1_.visit_parameters(prefix + "q1.", visit);
  q2_.visit_parameters(prefix + "q2.", visit);
}

SacAgent::SacAgent(const ObservationLayout& layout, int action_size, const SacNetworkConfig& config,
                   double initial_alpha, uint64_t seed)
    : actor(layout, action_size, config, seed),
      critic(layout, action_size, config, seed),
      target_critic(critic) {
  if (!(initial_alpha > 0)) throw InputError("sac: initial_alpha must be positive");
  log_alpha.reset(1, 1);
  log_alpha.value(0, 0) = static_cast<float>(std::log(initial_alpha));
}

ReplayBatch SacAgent::normalized(ReplayBatch batch) const {
  batch.observations.vector = actor.normalize(batch.observations.vector);
  batch.next_observations.vector = actor.normalize(batch.next_observations.vector);
  return batch;
}

// ---- losses ----------------------------------------------------------------------------------

double critic_loss(SacAgent& agent, const ReplayBatch& b, const nn::Matrix& next_noise, double gamma, bool accumulate,
                   double* q_mean) {
  return critic_loss_part(agent, b, next_noise, gamma, accumulate, q_mean, b.size());
}

double critic_loss_part(SacAgent& agent, const ReplayBatch& b, const nn::Matrix& next_noise, double gamma,
                        bool accumulate, double* q_mean, int total) {
  const int n = total;
  const double alpha = agent.alpha();
  // The target: a' from the current policy at s', the smaller target Q, the entropy term.
  const SacActor::Output next = agent.actor.forward(b.next_observations.vector, b.next_observations.image, nullptr);
  const nn::TanhGaussianSample a_next = nn::tanh_gaussian::reparameterize(next.mean, next.log_std, next_noise);
  const SacCritic::Output target = agent.target_critic.heads(
      agent.target_critic.features(b.next_observations.vector, b.next_observations.image, nullptr), a_next.action,
      nullptr);
  nn::RowVector y(b.size());
  for (int j = 0; j < b.size(); ++j) {
    const double soft_value = std::min(target.q1(j), target.q2(j)) - alpha * a_next.log_prob(j);
    y(j) = static_cast<float>(b.rewards(j) + gamma * (1.0 - b.terminated(j)) * soft_value);
  }

  SacCriticTape tape;
  SacCriticTape* t = accumulate ? &tape : nullptr;
  const SacCritic::Output q =
      agent.critic.heads(agent.critic.features(b.observations.vector, b.observations.image, t), b.actions, t);
  double loss = 0.0, mean = 0.0;
  nn::RowVector grad_q1(b.size()), grad_q2(b.size());
  for (int j = 0; j < b.size(); ++j) {
    const double d1 = double(q.q1(j)) - y(j), d2 = double(q.q2(j)) - y(j);
    loss += 0.5 * (d1 * d1 + d2 * d2) / n;
    mean += double(q.q1(j)) / n;
    grad_q1(j) = static_cast<float>(d1 / n);
    grad_q2(j) = static_cast<float>(d2 / n);
  }
  if (accumulate) agent.critic.backward(grad_q1, grad_q2, tape);
  if (q_mean) *q_mean = mean;
  return loss;
}

double actor_loss(SacAgent& agent, const ReplayBatch& b, const nn::Matrix& noise, bool accumulate,
                  nn::RowVector* log_probs) {
  return actor_loss_part(agent, b, noise, accumulate, log_probs, b.size());
}

double actor_loss_part(SacAgent& agent, const ReplayBatch& b, const nn::Matrix& noise, bool accumulate,
                       nn::RowVector* log_probs, int total) {
  const int n = total, m = b.size();
  const double alpha = agent.alpha();
  SacActorTape actor_tape;
  const SacActor::Output out =
      agent.actor.forward(b.observations.vector, b.observations.image, accumulate ? &actor_tape : nullptr);
  const nn::TanhGaussianSample s = nn::tanh_gaussian::reparameterize(out.mean, out.log_std, noise);
  // The critic's state features are constants here: only the heads are differentiated, for dQ/da.
  const nn::Matrix features = agent.critic.features(b.observations.vector, b.observations.image, nullptr);
  SacCriticTape critic_tape;
  const SacCritic::Output q = agent.critic.heads(features, s.action, accumulate ? &critic_tape : nullptr);
  double loss = 0.0;
  nn::RowVector grad_q1 = nn::RowVector::Zero(m), grad_q2 = nn::RowVector::Zero(m);
  for (int j = 0; j < m; ++j) {
    const bool first = q.q1(j) <= q.q2(j);
    loss += (alpha * s.log_prob(j) - (first ? q.q1(j) : q.q2(j))) / n;
    (first ? grad_q1 : grad_q2)(j) = static_cast<float>(-1.0 / n);
  }
  if (accumulate) {
    const nn::Matrix grad_action = agent.critic.backward(grad_q1, grad_q2, critic_tape);
    agent.critic.zero_grad();
    const nn::RowVector grad_log_prob = nn::RowVector::Constant(m, static_cast<float>(alpha / n));
    nn::Matrix grad_mean, grad_log_std;
    nn::tanh_gaussian::sample_backward(out.log_std, s, grad_action, grad_log_prob, &grad_mean, &grad_log_std);
    agent.actor.backward(grad_mean, grad_log_std, actor_tape);
  }
  if (log_probs) *log_probs = s.log_prob;
  return loss;
}

double alpha_loss(SacAgent& agent, const nn::RowVector& log_probs, double target_entropy, bool accumulate) {
  double excess = 0.0;  // mean(log pi + target_entropy) = target_entropy - entropy
  for (Eigen::Index j = 0; j < log_probs.cols(); ++j) excess += (double(log_probs(j)) + target_entropy) / log_probs.cols();
  const double log_alpha = agent.log_alpha.value(0, 0);
  if (accumulate) agent.log_alpha.grad(0, 0) += static_cast<float>(-excess);
  return -log_alpha * excess;
}

// ---- trainer ---------------------------------------------------------------------------------

SacTrainer::SacTrainer(VecEnv& env, SacAgent& agent, const SacConfig& config)
    : env_(env),
      agent_(agent),
      config_(config),
      target_entropy_(std::isnan(config.target_entropy) ? -double(env.action_size()) : config.target_entropy),
      actor_optimizer_(agent.actor.parameters(), nn::AdamConfig{config.actor_learning_rate}),
      critic_optimizer_(agent.critic.parameters(), nn::AdamConfig{config.critic_learning_rate}),
      alpha_optimizer_({nn::NamedParameter{"log_alpha", &agent.log_alpha}}, nn::AdamConfig{config.alpha_learning_rate}),
      pool_(kUpdateShards, ThreadPool::Caller::works),
      shards_(std::make_unique<SacShards>(agent, pool_, kUpdateShards)),
      replay_(config.replay_capacity, env.layout(), env.action_size(), config.image_range),
      action_rng_(derive_seed(config.seed, {hash_name("sac-actions")})),
      sample_rng_(derive_seed(config.seed, {hash_name("sac-replay")})),
      noise_rng_(derive_seed(config.seed, {hash_name("sac-noise")})) {
  validate(config);
  const ObservationLayout a = env.layout(), b = agent.actor.layout();
  if (a.vector_size != b.vector_size || a.image_size() != b.image_size() || env.action_size() != agent.actor.action_size())
    throw InputError("sac: the agent's observation layout or action size does not match the environment's");
  const long long per_iteration = static_cast<long long>(config.steps_per_env) * env.num_envs();
  total_iterations_ = std::max(1LL, config.total_steps / per_iteration);
  observations_ = env_.reset_all(derive_seed(config.seed, {hash_name("sac-envs")}));
  start_ = std::chrono::steady_clock::now();
}

SacTrainer::~SacTrainer() = default;

void SacTrainer::set_teacher_data(const TeacherData& data) {
  const RolloutBuffer& buffer = data.buffer;
  const ObservationLayout layout = agent_.actor.layout();
  if (buffer.observations.vector.rows() != layout.vector_size || buffer.observations.image.rows() != layout.image_size() ||
      buffer.actions.rows() != agent_.actor.action_size())
    throw InputError("sac+teacher: the teacher buffer's student observations do not match the agent's layout");
  if (data.last_observations.size() != buffer.envs())
    throw InputError("sac+teacher: the teacher data has no next observations (fill it with fill_teacher_buffer)");
  if (buffer.size() >= replay_.capacity() - replay_.size())
    throw InputError("sac+teacher: " + std::to_string(buffer.size()) + " teacher transitions leave no room in a replay "
                     "buffer of " + std::to_string(replay_.capacity()));
  for (int i = 0; i < buffer.size(); ++i) {
    // s' as TeacherData defines it; a terminated sample has none and never bootstraps, so its own
    // observation stands in.
    const NextState next_ref = next_state(data, i);
    const ObservationBatch* next = next_ref.batch ? next_ref.batch : &buffer.observations;
    const int column = next_ref.batch ? next_ref.column : i;
    const Eigen::VectorXf action = buffer.actions.col(i).cwiseMax(-1.0f).cwiseMin(1.0f);
    replay_.add_one(buffer.observations, i, action.data(), buffer.rewards[i], buffer.terminated[i] != 0, *next, column);
  }
  // The statistics the student starts from include the teacher's states, which it will see first.
  agent_.actor.update_normalizer(buffer.observations.vector);
  replay_.freeze();
}

SacLossTerms SacTrainer::update_on(const ReplayBatch& batch) {
  const int n = batch.size(), a = agent_.actor.action_size();
  SacLossTerms terms;
  terms.alpha = agent_.alpha();

  critic_optimizer_.zero_grad();
  // Both steps' passes on the shards (rl/sac_shards.h); the noise is drawn for the whole minibatch.
  terms.q_loss = shards_->critic_loss(batch, standard_normal(a, n, noise_rng_), config_.gamma, true, &terms.q_mean);
  if (config_.max_grad_norm > 0) nn::clip_grad_norm(critic_optimizer_.parameters(), config_.max_grad_norm);
  critic_optimizer_.step();

  actor_optimizer_.zero_grad();
  nn::RowVector log_probs;
  terms.actor_loss = shards_->actor_loss(batch, standard_normal(a, n, noise_rng_), true, &log_probs);
  if (config_.max_grad_norm > 0) nn::clip_grad_norm(actor_optimizer_.parameters(), config_.max_grad_norm);
  actor_optimizer_.step();
  terms.entropy = -log_probs.cast<double>().mean();

  alpha_optimizer_.zero_grad();
  terms.alpha_loss = alpha_loss(agent_, log_probs, target_entropy_, config_.autotune_alpha);
  if (config_.autotune_alpha) alpha_optimizer_.step();

  nn::polyak_update(agent_.critic, agent_.target_critic, config_.tau);
  ++updates_;
  return terms;
}

SacLossTerms SacTrainer::update() {
  return update_on(agent_.normalized(replay_.sample(config_.batch_size, sample_rng_)));
}

IterationStats SacTrainer::iterate() {
  const auto t0 = std::chrono::steady_clock::now();
  const int n = env_.num_envs(), a = env_.action_size();
  double q_loss = 0, actor = 0, entropy = 0, alpha = 0, frozen = 0;
  int updates = 0;
  for (int t = 0; t < config_.steps_per_env; ++t) {
    agent_.actor.update_normalizer(observations_.vector);
    nn::Matrix actions(a, n);
    if (env_steps_ < config_.learning_starts) {
      for (int e = 0; e < n; ++e)
        for (int k = 0; k < a; ++k) actions(k, e) = static_cast<float>(action_rng_.uniform(-1.0, 1.0));
    } else {
      const SacActor::Output out =
          agent_.actor.forward(agent_.actor.normalize(observations_.vector), observations_.image, nullptr);
      actions = nn::tanh_gaussian::sample(out.mean, out.log_std, action_rng_).action;
    }
    VecStep step = env_.step(actions);
    replay_.add_step(observations_, actions, step);  // s' of an ended episode: its final observation
    for (const EpisodeSummary& episode : step.finished) {
      recent_.add(episode);
      ++episodes_;
    }
    observations_ = std::move(step.observations);
    env_steps_ += n;

    if (env_steps_ < config_.learning_starts) continue;
    update_credit_ += n * config_.updates_per_step;
    for (; update_credit_ >= 1.0; update_credit_ -= 1.0) {
      const ReplayBatch batch = agent_.normalized(replay_.sample(config_.batch_size, sample_rng_));
      const SacLossTerms terms = update_on(batch);
      q_loss += terms.q_loss;
      actor += terms.actor_loss;
      entropy += terms.entropy;
      alpha += terms.alpha;
      frozen += double(batch.frozen_samples) / batch.size();
      ++updates;
    }
  }
  ++iteration_;

  IterationStats stats;
  stats.iteration = iteration_;
  stats.env_steps = env_steps_;
  stats.episodes = episodes_;
  recent_.summarise(stats);
  stats.policy_loss = updates ? actor / updates : kNaN;
  stats.value_loss = kNaN;
  stats.tad_loss = stats.approx_kl = stats.clip_fraction = stats.explained_variance = kNaN;
  stats.entropy = updates ? entropy / updates : kNaN;
  stats.q_loss = updates ? q_loss / updates : kNaN;
  stats.alpha = updates ? alpha / updates : agent_.alpha();
  stats.teacher_sample_fraction = replay_.frozen() > 0 && updates ? frozen / updates : kNaN;
  stats.learning_rate = config_.actor_learning_rate;
  stats.student_minibatches = updates;
  stats.teacher_minibatches = 0;
  set_iteration_timing(stats, double(config_.steps_per_env) * n, t0, start_);
  return stats;
}

}  // namespace offroad::rl
