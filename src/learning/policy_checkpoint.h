// A trained driving policy on disk, one format for every method: the policy network (an
// ActorCritic or a SacActor, rl/policy.h) with its observation normaliser, and what it was trained
// on - its role (privileged teacher or camera student) and the observation config - so whoever
// loads it rebuilds the identical observation.
//
// The checkpoint (nn/checkpoint.h) holds module and normaliser "policy"; metadata.extra holds
// "role", "observation" and "network" (the policy's network config) beside the trainer's own keys.
// A method may store modules that only continue its training beside "policy" (SAC: "critic",
// "target_critic"; the "log_alpha" in extra); loading the policy ignores them.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "learning/driving_observation.h"
#include "nn/checkpoint.h"
#include "rl/actor_critic.h"
#include "rl/policy.h"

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
  std::shared_ptr<rl::Policy> network;
  /// The network as an actor-critic, which a teacher always is (load_driving_policy checks).
  const rl::ActorCritic& actor_critic() const;
};

/// The observation layout of a role's network.
rl::ObservationLayout policy_layout(PolicyRole role, const DrivingObservationConfig& inputs);

/// Writes `network` as module "policy" with its role, observation config and network config in
/// metadata.extra (other extra keys kept), and `training_state` beside it; saves atomically.
void save_driving_policy(const std::filesystem::path& file, const rl::Policy& network, PolicyRole role,
                         const DrivingObservationConfig& inputs, nn::TrainingMetadata metadata,
                         const std::vector<std::pair<std::string, const nn::Module*>>& training_state = {});
/// Loads and checks a checkpoint written by save_driving_policy. Throws InputError naming the file
/// if it is missing, corrupt, of another role than `expected`, a teacher that is no actor-critic,
/// or its networks do not match.
DrivingPolicy load_driving_policy(const std::filesystem::path& file, PolicyRole expected);

}  // namespace offroad::learning
