// Soft actor-critic (Haarnoja et al. 2018, with automatic entropy tuning), the `sac` and
// `sac+teacher` rows of docs/method.md ("SAC and SAC+Teacher"). Read top to bottom: configuration,
// the networks, the three losses (each with its hand-written backward pass), the trainer. The
// actor is an rl::Policy (policy.h), stored and driven as every learned policy is.
//
// Networks (SB3 / CleanRL conventions in spirit):
//  - actor: [normalised vector; CNN(image)] -> MLP -> (mean, raw log-std), log_std = lo + (hi - lo)
//    (tanh(raw) + 1) / 2 (a smooth bound, as CleanRL), a = tanh(mean + exp(log_std) eps);
//  - critic: one CNN encoder shared by the twin Q heads Q1, Q2([features; a]) -> 1;
//  - target critic: a Polyak-averaged copy of the critic (encoder included).
// The actor and the critic each have their own encoder (SB3's default, share_features_extractor
// off): with one shared encoder, either the actor loss also shapes the critic's features (pulling
// them towards whatever raises Q) or one must decide that only the critic trains it (SAC-AE /
// DrQ); separate encoders keep each loss on its own parameters at the price of one more CNN pass
// per update. The two Q heads share theirs, as SB3's critic does: they see the same state, and
// their independence (the point of the min) comes from their own heads and initialisations.
//
// Losses on a minibatch of n transitions (s, a, r, d, s'), alpha = exp(log_alpha):
//   critic:  y = r + gamma (1 - d) (min_k Qtarg_k(s', a') - alpha log pi(a'|s')),  a' ~ pi(.|s')
//            L_Q = 1/2 sum_k mean((Q_k(s, a) - y)^2)        (y a constant)
//   actor:   L_pi = mean(alpha log pi(a~|s) - min_k Q_k(s, a~)),  a~ ~ pi(.|s) reparameterised
//            (only the actor's parameters get gradient; alpha and Q constants)
//   alpha:   L_alpha = -log_alpha mean(log pi(a~|s) + target_entropy)  (log pi a constant), so
//            alpha falls while the entropy -mean(log pi) is above target_entropy (default -|A|)
//            and rises while it is below.
// One update = sample a minibatch, a critic step, an actor step, an alpha step (on the actor
// step's log pi), then target <- (1 - tau) target + tau critic. Terminated transitions do not
// bootstrap; truncated ones do (the replay buffer keeps the episode's final observation as s').
//
// Acting: the first `learning_starts` environment steps are uniform random actions in [-1, 1]^A
// and no update runs; afterwards actions are sampled from pi and `updates_per_step` updates run
// per environment step (fractional values accumulate: 0.125 with 8 envs is one update per
// VecEnv step). At test time the action is tanh(mean).
//
// SAC+teacher: set_teacher_data() writes the teacher's transitions (fill_teacher_buffer, with the
// student's observations recorded) into the first slots of the replay buffer and freezes them:
// they are never overwritten, and the student's own transitions cycle first-in first-out through
// the remaining capacity - replay_capacity - T slots. With T = teacher_fraction x capacity (the
// pipeline fills exactly that many) the buffer is half teacher, half student once the student half
// is full. Minibatches are drawn uniformly over everything stored, so a minibatch's teacher share
// is T / (T + S) for S student transitions stored: 1 at the start, exactly 1/2 from the moment the
// student half is full (logged as teacher_sample_fraction).
#pragma once

#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <deque>
#include <filesystem>
#include <memory>
#include <optional>
#include <vector>

#include "core/thread_pool.h"
#include "nn/checkpoint.h"
#include "nn/distributions.h"
#include "nn/layers.h"
#include "nn/normalizer.h"
#include "nn/optim.h"
#include "rl/policy.h"
#include "rl/replay_buffer.h"
#include "rl/teacher_buffer.h"
#include "rl/training_log.h"
#include "rl/vec_env.h"

namespace offroad::rl {

class TrainingState;

// ---- configuration ---------------------------------------------------------------------------

/// The networks' shapes.
struct SacNetworkConfig {
  std::vector<int> actor_hidden = {256, 256};
  std::vector<int> critic_hidden = {256, 256};
  nn::Activation activation = nn::Activation::kRelu;
  double log_std_min = -5.0;
  double log_std_max = 2.0;
  /// Standardise the vector observation with running statistics (updated while acting).
  bool normalize_observations = true;
  /// Used only when the observation has an image (channels / height / width from the layout); the
  /// actor and the critic each build one.
  nn::CnnEncoderConfig encoder;
};
nlohmann::json to_json(const SacNetworkConfig& config);
/// Throws InputError naming the field.
SacNetworkConfig sac_network_config_from_json(const JsonField& field);

/// Every SAC hyperparameter (defaults: SB3's, except initial_alpha, see there).
struct SacConfig {
  long long total_steps = 1'000'000;  ///< environment steps
  int steps_per_env = 128;            ///< VecEnv steps per logged iteration (one CSV row)
  long replay_capacity = 1'000'000;   ///< transitions
  int batch_size = 256;
  long long learning_starts = 100;    ///< environment steps of random actions before the first update
  double updates_per_step = 1.0;      ///< gradient updates per environment step (may be fractional)
  double gamma = 0.99;
  double tau = 0.005;                 ///< Polyak coefficient of the target critic
  double actor_learning_rate = 3e-4;
  double critic_learning_rate = 3e-4;
  double alpha_learning_rate = 3e-4;
  /// Rewards here are ~0.1 per step (docs/learning.md), so SB3's alpha 1 would drown them in the
  /// entropy bonus for the first ~10^4 updates; 0.1 is SB3's "auto_0.1".
  double initial_alpha = 0.1;
  bool autotune_alpha = true;
  /// NaN: -action_size (SB3 / CleanRL).
  double target_entropy = std::numeric_limits<double>::quiet_NaN();
  double max_grad_norm = 0.0;         ///< > 0: clip each network's gradient norm (off in SB3)
  /// sac+teacher: the share of replay_capacity the frozen teacher transitions take.
  double teacher_fraction = 0.5;
  ReplayImageRange image_range;       ///< what images are quantised over (depth: [0, 1])
  int stats_window = 100;             ///< episodes averaged for the logged return / success rate
  uint64_t seed = 0;
};
/// Throws InputError naming the field if a hyperparameter is out of range.
void validate(const SacConfig& config);
nlohmann::json to_json(const SacConfig& config);

// ---- networks --------------------------------------------------------------------------------

struct SacActorTape {
  nn::Tape encoder, trunk;
  nn::Matrix raw_log_std;
};

/// The policy: mean and bounded log-std of the pre-tanh Gaussian, and the observation normaliser.
class SacActor : public Policy {
 public:
  SacActor(const ObservationLayout& layout, int action_size, const SacNetworkConfig& config, uint64_t seed);
  const ObservationLayout& layout() const override { return layout_; }
  int action_size() const override { return action_size_; }
  const SacNetworkConfig& config() const { return config_; }
  nlohmann::json network_config() const override { return to_json(config_); }

  /// The vector observation as the networks see it (identity if normalisation is off).
  nn::Matrix normalize(const nn::Matrix& raw_vector) const;
  void update_normalizer(const nn::Matrix& raw_vector);
  nn::RunningNormalizer& normalizer() { return normalizer_; }
  const nn::RunningNormalizer& normalizer() const { return normalizer_; }

  struct Output {
    nn::Matrix mean;     ///< action_size x n, pre-tanh
    nn::Matrix log_std;  ///< action_size x n, in [log_std_min, log_std_max]
  };
  /// `vector` normalised, `image` image_size x n or empty. Thread-safe without a tape.
  Output forward(const nn::Matrix& vector, const nn::Matrix& image, SacActorTape* tape) const;
  /// Accumulates the parameter gradients for dL/dmean and dL/dlog_std.
  void backward(const nn::Matrix& grad_mean, const nn::Matrix& grad_log_std, const SacActorTape& tape);
  /// tanh(mean) for raw observations: the deterministic test-time action.
  nn::Matrix act_deterministic(const ObservationBatch& raw) const override;

  nlohmann::json describe() const override;
  void visit_parameters(const std::string& prefix,
                        const std::function<void(const std::string&, nn::Parameter&)>& visit) override;

 protected:
  nn::RunningNormalizer& observation_normalizer() override { return normalizer_; }
  const nn::RunningNormalizer& observation_normalizer() const override { return normalizer_; }

 private:
  ObservationLayout layout_;
  int action_size_;
  SacNetworkConfig config_;
  std::optional<nn::Sequential> encoder_;
  nn::Sequential trunk_;  ///< features -> 2 * action_size (mean rows first, then raw log-std)
  nn::RunningNormalizer normalizer_;
};

struct SacCriticTape {
  nn::Tape encoder, q1, q2;
  bool has_encoder_tape = false;
};

/// The twin Q networks over one shared encoder. Copyable (the target critic is a copy).
class SacCritic : public nn::Module {
 public:
  SacCritic(const ObservationLayout& layout, int action_size, const SacNetworkConfig& config, uint64_t seed);
  int action_size() const { return action_size_; }

  /// The state features the heads see: [vector; CNN(image)]. With a tape, the encoder's.
  nn::Matrix features(const nn::Matrix& vector, const nn::Matrix& image, SacCriticTape* tape) const;
  struct Output {
    nn::RowVector q1, q2;
  };
  /// Q1, Q2 of (features, actions).
  Output heads(const nn::Matrix& features, const nn::Matrix& actions, SacCriticTape* tape) const;
  /// Accumulates parameter gradients for dL/dq1, dL/dq2 (heads, and the encoder if the tape has
  /// it); returns dL/dactions.
  nn::Matrix backward(const nn::RowVector& grad_q1, const nn::RowVector& grad_q2, const SacCriticTape& tape);

  nlohmann::json describe() const override;
  void visit_parameters(const std::string& prefix,
                        const std::function<void(const std::string&, nn::Parameter&)>& visit) override;

 private:
  ObservationLayout layout_;
  int action_size_;
  std::optional<nn::Sequential> encoder_;
  nn::Sequential q1_, q2_;
};

/// Everything SAC learns: actor, critic, target critic and log alpha.
struct SacAgent {
  SacAgent(const ObservationLayout& layout, int action_size, const SacNetworkConfig& config, double initial_alpha,
           uint64_t seed);
  SacActor actor;
  SacCritic critic;
  SacCritic target_critic;    ///< starts equal to the critic
  nn::Parameter log_alpha;    ///< 1 x 1
  double alpha() const { return std::exp(double(log_alpha.value(0, 0))); }
  /// A replay batch with its vector observations (both s and s') normalised by the actor's
  /// current statistics: what the losses take.
  ReplayBatch normalized(ReplayBatch batch) const;
};

// ---- losses ----------------------------------------------------------------------------------

struct SacLossTerms {
  double q_loss = 0.0;        ///< L_Q
  double q_mean = 0.0;        ///< mean of Q1(s, a) over the batch
  double actor_loss = 0.0;    ///< L_pi
  double alpha_loss = 0.0;    ///< L_alpha
  double entropy = 0.0;       ///< -mean(log pi(a~|s)) of the actor step's sample
  double alpha = 0.0;         ///< alpha used by the update (before its own step)
};

/// L_Q on a normalised batch with the next actions' noise given (action_size x n, standard
/// normal). With `accumulate`, adds dL_Q/dtheta into the critic's gradients.
double critic_loss(SacAgent& agent, const ReplayBatch& batch, const nn::Matrix& next_noise, double gamma,
                   bool accumulate, double* q_mean = nullptr);
/// L_pi on a normalised batch with the reparameterisation noise given. With `accumulate`, adds
/// dL_pi/dtheta into the actor's gradients; the critic's gradients are left zero (its heads are
/// back-propagated through for dQ/da and then cleared). `log_probs` (optional) receives log pi(a~|s).
double actor_loss(SacAgent& agent, const ReplayBatch& batch, const nn::Matrix& noise, bool accumulate,
                  nn::RowVector* log_probs = nullptr);
/// critic_loss's and actor_loss's part for some columns of a minibatch of `total` samples: the
/// per-sample terms (loss, gradients, q_mean) are divided by `total`, so the parts of the columns
/// add up to the whole minibatch's (SacShards). With total = batch.size() they are the functions above.
double critic_loss_part(SacAgent& agent, const ReplayBatch& batch, const nn::Matrix& next_noise, double gamma,
                        bool accumulate, double* q_mean, int total);
double actor_loss_part(SacAgent& agent, const ReplayBatch& batch, const nn::Matrix& noise, bool accumulate,
                       nn::RowVector* log_probs, int total);
/// L_alpha for the sampled log pi; with `accumulate`, adds dL_alpha/dlog_alpha into its gradient.
double alpha_loss(SacAgent& agent, const nn::RowVector& log_probs, double target_entropy, bool accumulate);

// ---- trainer ---------------------------------------------------------------------------------

class SacShards;

class SacTrainer {
 public:
  /// `env` and `agent` must outlive the trainer; the envs are reset here from the config's seed.
  SacTrainer(VecEnv& env, SacAgent& agent, const SacConfig& config);
  ~SacTrainer();

  /// SAC+teacher: stores the teacher's transitions (student observations, the teacher's actions
  /// clipped to [-1, 1] as the env received them, rewards, terminal flags; s' as TeacherData
  /// documents it) in the replay buffer and freezes them. Throws InputError if the layout differs,
  /// the data lacks next observations, or it leaves no room for the student's.
  void set_teacher_data(const TeacherData& data);

  /// steps_per_env VecEnv steps, each followed by its share of updates.
  IterationStats iterate();
  /// One update on a freshly sampled minibatch (requires a non-empty buffer).
  SacLossTerms update();

  long long total_iterations() const { return total_iterations_; }
  long long iteration() const { return iteration_; }
  long long env_steps() const { return env_steps_; }
  long long updates() const { return updates_; }
  double target_entropy() const { return target_entropy_; }
  const ReplayBuffer& replay() const { return replay_; }
  const SacConfig& config() const { return config_; }

  /// The trainer's part of a resume state (sac_state.cc): the actor and its normaliser, the critic,
  /// the target critic, log alpha, the three Adams, the three streams, the counters and the update
  /// credit, every action the envs were stepped with since the constructor's reset (`actions`:
  /// RecordingVecEnv::actions(), float32) and hashes of the replay buffer and of the envs'
  /// observations. The replay buffer is not stored (~1.65 GB at the full profile).
  void save_state(TrainingState& state, const std::vector<float>& actions) const;
  /// Restores a trainer fresh from its constructor (and set_teacher_data() for sac+teacher): the
  /// learner, then the replay buffer regenerated by stepping the envs with the recorded actions
  /// and storing each transition as iterate() does (SAC's policy is not needed for that); the
  /// buffer's content hash and the envs' observations are checked (InputError naming the state file).
  void restore_state(const TrainingState& state);

 private:
  SacLossTerms update_on(const ReplayBatch& batch);

  VecEnv& env_;
  SacAgent& agent_;
  SacConfig config_;
  double target_entropy_;
  nn::Adam actor_optimizer_, critic_optimizer_, alpha_optimizer_;
  /// The critic and actor steps' passes on kUpdateShards column shards (rl/sac_shards.h).
  ThreadPool pool_;
  std::unique_ptr<SacShards> shards_;
  ReplayBuffer replay_;
  ObservationBatch observations_;
  Rng action_rng_, sample_rng_, noise_rng_;
  double update_credit_ = 0.0;
  RecentEpisodes recent_{config_.stats_window};
  long long total_iterations_ = 0, iteration_ = 0, env_steps_ = 0, episodes_ = 0, updates_ = 0;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace offroad::rl
