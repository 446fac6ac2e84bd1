#include "rl/trainer.h"

#include <cmath>
#include <limits>

#include "offroad/error.h"
#include "rl/tadpo.h"

namespace offroad::rl {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void require(bool ok, const std::string& what) {
  if (!ok) throw InputError("ppo config: " + what);
}

double explained_variance(const std::vector<float>& values, const std::vector<float>& returns) {
  const size_t n = returns.size();
  if (n < 2) return kNaN;
  double mean_r = 0, mean_d = 0;
  for (size_t i = 0; i < n; ++i) mean_r += returns[i], mean_d += returns[i] - values[i];
  mean_r /= n;
  mean_d /= n;
  double var_r = 0, var_d = 0;
  for (size_t i = 0; i < n; ++i) {
    var_r += (returns[i] - mean_r) * (returns[i] - mean_r);
    const double d = returns[i] - values[i] - mean_d;
    var_d += d * d;
  }
  return var_r > 0 ? 1.0 - var_d / var_r : kNaN;
}

}  // namespace

void validate(const PpoConfig& c) {
  require(c.total_steps > 0, "total_steps " + std::to_string(c.total_steps) + " must be positive");
  require(c.steps_per_env > 0, "steps_per_env " + std::to_string(c.steps_per_env) + " must be positive");
  require(c.epochs > 0, "epochs " + std::to_string(c.epochs) + " must be positive");
  require(c.minibatch_size > 1, "minibatch_size " + std::to_string(c.minibatch_size) + " must be at least 2");
  require(c.learning_rate > 0 && std::isfinite(c.learning_rate), "learning_rate must be positive");
  require(c.gamma > 0 && c.gamma <= 1, "gamma " + std::to_string(c.gamma) + " must be in (0, 1]");
  require(c.gae_lambda >= 0 && c.gae_lambda <= 1, "gae_lambda " + std::to_string(c.gae_lambda) + " must be in [0, 1]");
  require(c.loss.clip > 0, "clip must be positive");
  require(c.loss.value_clip > 0, "value_clip must be positive");
  require(c.loss.vf_coef >= 0 && c.loss.ent_coef >= 0, "vf_coef and ent_coef must be >= 0");
  require(c.max_grad_norm > 0, "max_grad_norm must be positive");
  require(c.target_kl >= 0, "target_kl must be >= 0");
  require(c.stats_window > 0, "stats_window must be positive");
}

nlohmann::json to_json(const PpoConfig& c) {
  return {{"total_steps", c.total_steps},       {"steps_per_env", c.steps_per_env},
          {"epochs", c.epochs},                 {"minibatch_size", c.minibatch_size},
          {"learning_rate", c.learning_rate},   {"anneal_learning_rate", c.anneal_learning_rate},
          {"gamma", c.gamma},                   {"gae_lambda", c.gae_lambda},
          {"clip", c.loss.clip},                {"normalize_advantages", c.loss.normalize_advantages},
          {"clip_value_loss", c.loss.clip_value_loss}, {"value_clip", c.loss.value_clip},
          {"ent_coef", c.loss.ent_coef},        {"vf_coef", c.loss.vf_coef},
          {"max_grad_norm", c.max_grad_norm},   {"target_kl", c.target_kl},
          {"seed", c.seed}};
}

nlohmann::json to_json(const TadpoConfig& c) {
  return {{"tad_coef", c.loss.tad_coef},
          {"teacher_ent_coef", c.loss.teacher_ent_coef},
          {"eps_t", c.loss.eps_t},
          {"teacher_probability", c.teacher_probability},
          {"teacher_steps_per_env", c.teacher_steps_per_env}};
}

nlohmann::json to_json(const PpoBcConfig& c) {
  return {{"bc_coef", c.bc_coef}, {"teacher_steps_per_env", c.teacher_steps_per_env}};
}

PpoTrainer::PpoTrainer(VecEnv& env, ActorCritic& policy, const PpoConfig& config)
    : env_(env),
      policy_(policy),
      config_(config),
      optimizer_(policy.parameters(), nn::AdamConfig{config.learning_rate}),
      buffer_(config.steps_per_env, env.num_envs(), env.layout(), env.action_size()),
      action_rng_(derive_seed(config.seed, {hash_name("ppo-actions")})),
      minibatch_rng_(derive_seed(config.seed, {hash_name("ppo-minibatches")})),
      schedule_rng_(derive_seed(config.seed, {hash_name("tadpo-schedule")})) {
  validate(config);
  const ObservationLayout a = env.layout(), b = policy.layout();
  if (a.vector_size != b.vector_size || a.image_size() != b.image_size() || env.action_size() != policy.action_size())
    throw InputError("ppo: the policy's observation layout or action size does not match the environment's");
  const long long per_iteration = static_cast<long long>(config.steps_per_env) * env.num_envs();
  total_iterations_ = std::max(1LL, config.total_steps / per_iteration);
  observations_ = env_.reset_all(derive_seed(config.seed, {hash_name("ppo-envs")}));
  start_ = std::chrono::steady_clock::now();
}

void PpoTrainer::set_teacher_data(TeacherData data, const TadpoConfig& config) {
  if (!(config.teacher_probability >= 0 && config.teacher_probability <= 1))
    throw InputError("tadpo config: teacher_probability must be in [0, 1]");
  if (config.loss.eps_t <= 0) throw InputError("tadpo config: eps_t must be positive");
  const ObservationBatch& obs = data.buffer.observations;
  if (obs.vector.rows() != policy_.layout().vector_size || obs.image.rows() != policy_.layout().image_size() ||
      data.buffer.actions.rows() != policy_.action_size())
    throw InputError("tadpo: the teacher buffer's student observations do not match the policy's layout");
  if (bc_data_) throw InputError("tadpo: the trainer already has PPO+BC data");
  teacher_ = std::move(data);
  tadpo_ = config;
}

void PpoTrainer::set_bc_data(TeacherData data, const PpoBcConfig& config) {
  if (!(config.bc_coef >= 0 && std::isfinite(config.bc_coef)))
    throw InputError("ppo+bc config: bc_coef " + std::to_string(config.bc_coef) + " must be >= 0");
  if (teacher_) throw InputError("ppo+bc: the trainer already has TADPO teacher data");
  const ObservationBatch& obs = data.buffer.observations;
  if (obs.size() == 0) throw InputError("ppo+bc: the teacher buffer is empty");
  if (obs.vector.rows() != policy_.layout().vector_size || obs.image.rows() != policy_.layout().image_size() ||
      data.buffer.actions.rows() != policy_.action_size())
    throw InputError("ppo+bc: the teacher buffer's student observations do not match the policy's layout");
  bc_data_ = std::move(data);
  ppo_bc_ = config;
}

nn::RowVector PpoTrainer::values_of(const ObservationBatch& raw) const {
  return policy_.forward(policy_.normalize(raw.vector), raw.image, nullptr, true).value;
}

void PpoTrainer::collect_rollout(IterationStats& stats) {
  const int n = env_.num_envs();
  for (int t = 0; t < config_.steps_per_env; ++t) {
    // The buffer keeps the observations as normalised at acting time, so the first epoch's ratio
    // is exactly 1 even though the statistics keep moving during the rollout.
    policy_.update_normalizer(observations_.vector);
    ObservationBatch acted = observations_;
    acted.vector = policy_.normalize(observations_.vector);
    const ActorCriticOutput out = policy_.forward(acted.vector, acted.image, nullptr, true);
    const nn::Matrix actions = policy_.distribution().sample(out.mean, action_rng_);
    const nn::RowVector log_probs = policy_.distribution().log_prob(out.mean, actions);

    VecStep step = env_.step(actions.cwiseMax(-1.0f).cwiseMin(1.0f));
    nn::RowVector final_values = nn::RowVector::Zero(n);
    bool any_truncated = false;
    for (int e = 0; e < n; ++e) any_truncated |= step.truncated[e] != 0;
    if (any_truncated) final_values = values_of(step.final_observations);
    buffer_.add(t, acted, actions, log_probs, out.value, step, final_values);
    for (const EpisodeSummary& episode : step.finished) {
      recent_.add(episode);
      ++episodes_;
    }
    observations_ = std::move(step.observations);
  }
  buffer_.compute_advantages(values_of(observations_), config_.gamma, config_.gae_lambda);
  env_steps_ += static_cast<long long>(config_.steps_per_env) * n;
  stats.explained_variance = explained_variance(buffer_.values, buffer_.returns);
}

void PpoTrainer::update(IterationStats& stats) {
  const std::vector<nn::NamedParameter>& parameters = optimizer_.parameters();
  const auto normalize = [this](const nn::Matrix& raw) { return policy_.normalize(raw); };
  double policy_loss = 0, value_loss = 0, entropy = 0, kl = 0, clip_fraction = 0, tad = 0, bc = 0;
  int students = 0, teachers = 0;
  bool stop = false;
  // Each minibatch's passes run as kUpdateShards shards on both cores (rl/actor_critic_pass.h),
  // while the env pool sleeps between collections; the loss is still the whole minibatch's.
  ThreadPool pool(kUpdateShards, ThreadPool::Caller::works);
  ShardedPass pass(policy_, pool, kUpdateShards);
  for (int epoch = 0; epoch < config_.epochs && !stop; ++epoch) {
    const auto student_batches = shuffled_minibatches(buffer_.size(), config_.minibatch_size, minibatch_rng_);
    std::vector<std::vector<int>> teacher_batches;
    std::vector<MinibatchSource> order(student_batches.size(), MinibatchSource::student);
    if (teacher_) {
      teacher_batches = shuffled_minibatches(teacher_->buffer.size(), config_.minibatch_size, minibatch_rng_);
      order = tadpo_schedule(static_cast<int>(student_batches.size()), static_cast<int>(teacher_batches.size()),
                             tadpo_.teacher_probability, schedule_rng_);
    }
    size_t next_student = 0, next_teacher = 0;
    for (MinibatchSource source : order) {
      optimizer_.zero_grad();
      if (source == MinibatchSource::student) {
        const LossTerms terms = ppo_loss(pass, buffer_.gather(student_batches[next_student++]), config_.loss, true);
        if (config_.target_kl > 0 && terms.approx_kl > config_.target_kl) {
          stop = true;
          break;
        }
        policy_loss += terms.policy_loss;
        value_loss += terms.value_loss;
        entropy += terms.entropy;
        kl += terms.approx_kl;
        clip_fraction += terms.clip_fraction;
        ++students;
        if (bc_data_) {
          if (next_bc_batch_ >= bc_batches_.size()) {
            bc_batches_ = shuffled_minibatches(bc_data_->buffer.size(), config_.minibatch_size, minibatch_rng_);
            next_bc_batch_ = 0;
          }
          const Minibatch batch = bc_data_->buffer.gather(bc_batches_[next_bc_batch_++], normalize);
          bc += bc_loss(pass, batch.observations, batch.actions, ppo_bc_.bc_coef);
          ++teachers;
        }
      } else {
        const Minibatch batch = teacher_->buffer.gather(teacher_batches[next_teacher++], normalize);
        tad += tad_loss(pass, batch, tadpo_.loss, true).policy_loss;
        ++teachers;
      }
      nn::clip_grad_norm(parameters, config_.max_grad_norm);
      optimizer_.step();
    }
  }
  stats.student_minibatches = students;
  stats.teacher_minibatches = teachers;
  stats.policy_loss = students ? policy_loss / students : kNaN;
  stats.value_loss = students ? value_loss / students : kNaN;
  stats.entropy = students ? entropy / students : policy_.distribution().entropy();
  stats.approx_kl = students ? kl / students : kNaN;
  stats.clip_fraction = students ? clip_fraction / students : kNaN;
  stats.tad_loss = teacher_ && teachers ? tad / teachers : kNaN;
  stats.bc_loss = bc_data_ && teachers ? bc / teachers : kNaN;
}

IterationStats PpoTrainer::iterate() {
  const auto t0 = std::chrono::steady_clock::now();
  IterationStats stats;
  const double fraction = config_.anneal_learning_rate
                              ? std::max(0.0, 1.0 - double(iteration_) / double(total_iterations_))
                              : 1.0;
  stats.learning_rate = fraction * config_.learning_rate;
  optimizer_.set_learning_rate(stats.learning_rate);
  collect_rollout(stats);
  update(stats);
  ++iteration_;

  stats.iteration = iteration_;
  stats.env_steps = env_steps_;
  stats.episodes = episodes_;
  recent_.summarise(stats);
  set_iteration_timing(stats, double(config_.steps_per_env) * env_.num_envs(), t0, start_);
  return stats;
}

void PpoTrainer::train(TrainingLog* log, std::ostream* progress) {
  while (iteration_ < total_iterations_) {
    const IterationStats stats = iterate();
    if (log) log->append(stats);
    if (progress) *progress << progress_line(stats, total_iterations_, total_iterations_ * config_.steps_per_env *
                                                                           env_.num_envs())
                            << std::endl;
  }
}

}  // namespace offroad::rl
