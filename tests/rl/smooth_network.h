// The actor-critic the loss gradient checks run on: small, with a CNN encoder, and smooth (tanh, no
// observation normaliser), so a finite-difference step never crosses a kink.
#pragma once

#include "rl/actor_critic.h"

namespace offroad::rl::testing {

inline ActorCriticConfig smooth_config() {
  ActorCriticConfig c;
  c.actor_hidden = {8};
  c.critic_hidden = {8};
  c.initial_log_std = -0.3;
  c.normalize_observations = false;
  c.encoder.convs = {{3, 3, 2}};
  c.encoder.features = 5;
  c.encoder.activation = nn::Activation::kTanh;  // smooth, so finite differences see no kinks
  return c;
}

}  // namespace offroad::rl::testing
