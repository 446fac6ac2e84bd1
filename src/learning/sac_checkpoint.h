// The SAC student's policy checkpoint: the agent with the driving observation config it was
// trained on (rl/sac.h knows nothing of driving, so the checkpoint that records the observation
// lives here, next to the other policy checkpoints, policy_checkpoint.h).
#pragma once

#include <filesystem>
#include <memory>

#include "learning/driving_observation.h"
#include "nn/checkpoint.h"
#include "rl/sac.h"

namespace offroad::learning {

/// A loaded SAC student policy.
struct SacPolicy {
  DrivingObservationConfig inputs;
  nn::TrainingMetadata metadata;
  std::shared_ptr<SacActor> actor;
};
/// Writes the agent (actor with its normaliser, critic, target critic, alpha) with the role
/// "student", the observation config and the network config into metadata.extra; atomic.
void save_sac_policy(const std::filesystem::path& file, const SacAgent& agent, const DrivingObservationConfig& inputs,
                     nn::TrainingMetadata metadata);
/// Loads the actor of a save_sac_policy() checkpoint. Throws InputError naming the file if it is
/// missing, corrupt, not a SAC checkpoint, or its networks do not match.
SacPolicy load_sac_policy(const std::filesystem::path& file);

}  // namespace offroad::learning
