// The actor-critic network of PPO and TADPO: an optional CNN encoder for the image part of the
// observation, separate MLP trunks for the policy mean and the state value over
// [normalised vector observation; image features], and a diagonal Gaussian with a
// state-independent log-std. The running observation normaliser is part of it.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "nn/checkpoint.h"
#include "nn/distributions.h"
#include "nn/layers.h"
#include "nn/normalizer.h"
#include "rl/policy.h"
#include "rl/vec_env.h"

namespace offroad::rl {

struct ActorCriticConfig {
  std::vector<int> actor_hidden = {64, 64};
  std::vector<int> critic_hidden = {64, 64};
  nn::Activation activation = nn::Activation::kTanh;
  double initial_log_std = 0.0;
  /// Standardise the vector observation with running statistics (updated during rollouts).
  bool normalize_observations = true;
  /// >= 0: a residual policy. The action_size vector features from this index are a base action
  /// (e.g. the PID tracker's, TeacherBase::pid): they bypass the normaliser and are added to the
  /// policy mean, so the network learns a correction and starts (last layer gain 0.01) at the base.
  int base_action_offset = -1;
  /// Used only when the observation layout has an image (its channels/height/width are taken from
  /// the layout).
  nn::CnnEncoderConfig encoder;
};
nlohmann::json to_json(const ActorCriticConfig& config);
/// Throws InputError naming the field.
ActorCriticConfig actor_critic_config_from_json(const JsonField& field);

/// What forward() saved for backward().
struct ActorCriticTape {
  nn::Tape encoder, actor, critic;
  bool has_critic = false;
};

/// The policy mean (action_size x n) and the state value (1 x n; empty if not asked for).
struct ActorCriticOutput {
  nn::Matrix mean;
  nn::RowVector value;
};

class ActorCritic : public Policy {
 public:
  /// Builds and initialises the networks from `seed` (the policy mean's last layer with gain 0.01,
  /// the value's with gain 1, as in CleanRL / SB3).
  ActorCritic(const ObservationLayout& layout, int action_size, const ActorCriticConfig& config, uint64_t seed);

  const ObservationLayout& layout() const override { return layout_; }
  int action_size() const override { return distribution_.action_size(); }
  const ActorCriticConfig& config() const { return config_; }
  nlohmann::json network_config() const override { return to_json(config_); }

  /// The vector observation as the networks see it (identity if normalisation is off).
  nn::Matrix normalize(const nn::Matrix& raw_vector) const;
  /// Merges raw observations into the running statistics (no-op if normalisation is off).
  void update_normalizer(const nn::Matrix& raw_vector);
  nn::RunningNormalizer& normalizer() { return normalizer_; }
  const nn::RunningNormalizer& normalizer() const { return normalizer_; }

  /// `vector` is the *normalised* vector observation (vector_size x n), `image` image_size x n (or
  /// empty when the layout has none). With `with_value` false the critic is skipped. Thread-safe
  /// without a tape.
  ActorCriticOutput forward(const nn::Matrix& vector, const nn::Matrix& image, ActorCriticTape* tape,
                            bool with_value = true) const;
  /// Accumulates parameter gradients for dLoss/dmean and dLoss/dvalue (null: the value was not
  /// part of the loss, and the critic's parameters receive nothing).
  void backward(const nn::Matrix& grad_mean, const nn::RowVector* grad_value, const ActorCriticTape& tape);

  nn::DiagonalGaussian& distribution() { return distribution_; }
  const nn::DiagonalGaussian& distribution() const { return distribution_; }
  nn::Sequential& actor() { return actor_; }
  nn::Sequential& critic() { return critic_; }
  bool has_encoder() const { return encoder_.has_value(); }

  /// The deterministic action (the mean, clipped to [-1, 1]) for raw observations.
  nn::Matrix act_deterministic(const ObservationBatch& raw) const override;

  nlohmann::json describe() const override;
  void visit_parameters(const std::string& prefix,
                        const std::function<void(const std::string&, nn::Parameter&)>& visit) override;

 protected:
  nn::RunningNormalizer& observation_normalizer() override { return normalizer_; }
  const nn::RunningNormalizer& observation_normalizer() const override { return normalizer_; }

 private:
  nn::Matrix features(const nn::Matrix& vector, const nn::Matrix& image, nn::Tape* encoder_tape) const;
  ObservationLayout layout_;
  ActorCriticConfig config_;
  std::optional<nn::Sequential> encoder_;
  nn::Sequential actor_, critic_;
  nn::DiagonalGaussian distribution_;
  nn::RunningNormalizer normalizer_;
};

}  // namespace offroad::rl
