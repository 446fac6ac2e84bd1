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

ObservationLayout policy_layout(PolicyRole role, const DrivingObservationConfig& inputs) {
  return role == PolicyRole::teacher ? teacher_layout(inputs) : student_layout(inputs);
}

void save_driving_policy(const std::filesystem::path& file, const ActorCritic& network, PolicyRole role,
                         const DrivingObservationConfig& inputs, nn::TrainingMetadata metadata) {
  if (!metadata.extra.is_object()) metadata.extra = nlohmann::json::object();
  metadata.extra["role"] = role_name(role);
  metadata.extra["observation"] = to_json(inputs);
  metadata.extra["network"] = to_json(network.config());
  nn::CheckpointWriter writer(std::move(metadata));
  network.save_to(writer, kModule);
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
  const ActorCriticConfig network = actor_critic_config_from_json(extra["network"]);
  out.network = std::make_shared<ActorCritic>(policy_layout(expected, out.inputs), 2, network, 0);
  try {
    out.network->load_from(reader, kModule);
  } catch (const InputError& e) {
    const std::string what = e.what();
    throw InputError(what.rfind(file.string(), 0) == 0 ? what : file.string() + ": " + what);
  }
  return out;
}

}  // namespace offroad::learning
