// A trained driving policy on disk: the actor-critic (networks + observation normaliser) and what
// it was trained on - its role (privileged teacher or camera student) and the observation config -
// so whoever loads it rebuilds the identical observation.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "learning/driving_observation.h"
#include "nn/checkpoint.h"
#include "rl/actor_critic.h"

namespace offroad::learning {

/// Where `offroad train <method> --seed S` writes by default: baselines/<method>/seed<S>/.
std::filesystem::path default_run_dir(const std::string& method, uint64_t seed);
/// The default checkpoint of a method: default_run_dir(method, 0) / "policy.ckpt".
std::filesystem::path default_checkpoint(const std::string& method);

enum class PolicyRole { teacher, student };
const char* role_name(PolicyRole role);

/// A loaded policy checkpoint.
struct DrivingPolicy {
  PolicyRole role = PolicyRole::student;
  DrivingObservationConfig inputs;
  nn::TrainingMetadata metadata;
  std::shared_ptr<ActorCritic> network;
};

/// The observation layout of a role's network.
ObservationLayout policy_layout(PolicyRole role, const DrivingObservationConfig& inputs);

/// Writes `network` with its role and observation config into metadata.extra (other extra keys
/// kept) and saves atomically.
void save_driving_policy(const std::filesystem::path& file, const ActorCritic& network, PolicyRole role,
                         const DrivingObservationConfig& inputs, nn::TrainingMetadata metadata);
/// Loads and checks a checkpoint written by save_driving_policy. Throws InputError naming the file
/// if it is missing, corrupt, of another role than `expected`, or its networks do not match.
DrivingPolicy load_driving_policy(const std::filesystem::path& file, PolicyRole expected);

}  // namespace offroad::learning
