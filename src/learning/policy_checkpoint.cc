#include "learning/policy_checkpoint.h"

#include "core/json_reader.h"
#include "core/paths.h"
#include "offroad/error.h"

namespace offroad::learning {

namespace {
constexpr const char* kModule = "policy";
}

std::filesystem::path default_run_dir(const std::string& method, uint64_t seed) {
  return data_path("baselines/" + method + "/seed" + std::to_string(seed));
}

std::filesystem::path default_checkpoint(const std::string& method) {
  return default_run_dir(method, 0) / "policy.ckpt";
}

const char* role_name(PolicyRole role) { return role == PolicyRole::teacher ? "teacher" : "student"; }

const rl::ActorCritic& DrivingPolicy::actor_critic() const {
  const auto* network_as_actor_critic = dynamic_cast<const rl::ActorCritic*>(network.get());
  OFFROAD_CHECK(network_as_actor_critic, "the policy is no actor-critic");
  return *network_as_actor_critic;
}

rl::ObservationLayout policy_layout(PolicyRole role, const DrivingObservationConfig& inputs) {
  return role == PolicyRole::teacher ? teacher_layout(inputs) : student_layout(inputs);
}

void save_driving_policy(const std::filesystem::path& file, const rl::Policy& network, PolicyRole role,
                         const DrivingObservationConfig& inputs, nn::TrainingMetadata metadata,
                         const std::vector<std::pair<std::string, const nn::Module*>>& training_state) {
  if (!metadata.extra.is_object()) metadata.extra = nlohmann::json::object();
  metadata.extra["role"] = role_name(role);
  metadata.extra["observation"] = to_json(inputs);
  metadata.extra["network"] = network.network_config();
  nn::CheckpointWriter writer(std::move(metadata));
  network.save_to(writer, kModule);
  for (const auto& [name, module] : training_state) writer.add_module(name, *module);
  writer.save(file);
}

DrivingPolicy load_driving_policy(const std::filesystem::path& file, PolicyRole expected) {
  if (!std::filesystem::is_regular_file(file))
    throw InputError(file.string() + ": no such policy checkpoint (train one with `offroad train`)");
  const nn::CheckpointReader reader(file);
  DrivingPolicy out;
  out.metadata = reader.metadata();
  const JsonField extra(out.metadata.extra, file.string(), "metadata.extra");
  if (!extra.is_object() || !extra.has("role") || !extra.has("observation") || !extra.has("network"))
    throw InputError(file.string() + ": not a driving policy checkpoint (metadata.extra lacks role, observation, network)");
  const std::string role = extra["role"].string();
  if (role != role_name(expected))
    throw InputError(file.string() + ": holds a " + role + " policy, but a " + role_name(expected) + " is needed");
  out.role = expected;
  out.inputs = driving_observation_config_from_json(extra["observation"]);
  // a teacher labels the teacher buffer with its critic and its Gaussian (rl::ActorCriticTeacher)
  if (expected == PolicyRole::teacher && reader.has_module(kModule)) {
    const nlohmann::json& architecture = reader.architecture(kModule);
    if (architecture.is_object() && architecture.contains("type") && architecture["type"] != "ActorCritic")
      throw InputError(file.string() +
                       ": its teacher policy is no actor-critic (a teacher is trained by `offroad train teacher`)");
  }
  try {
    out.network = rl::policy_from_checkpoint(reader, kModule, policy_layout(expected, out.inputs), 2, extra["network"]);
  } catch (const InputError& e) {
    const std::string what = e.what();
    throw InputError(what.rfind(file.string(), 0) == 0 ? what : file.string() + ": " + what);
  }
  return out;
}

}  // namespace offroad::learning
