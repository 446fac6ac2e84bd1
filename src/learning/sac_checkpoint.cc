#include "learning/sac_checkpoint.h"

#include "core/json_reader.h"
#include "offroad/error.h"

namespace offroad::learning {

void save_sac_policy(const std::filesystem::path& file, const SacAgent& agent, const DrivingObservationConfig& inputs,
                     nn::TrainingMetadata metadata) {
  if (!metadata.extra.is_object()) metadata.extra = nlohmann::json::object();
  metadata.extra["role"] = "student";
  metadata.extra["observation"] = to_json(inputs);
  metadata.extra["sac_network"] = to_json(agent.actor.config());
  metadata.extra["log_alpha"] = agent.log_alpha.value(0, 0);
  nn::CheckpointWriter writer(std::move(metadata));
  writer.add_module("actor", agent.actor);
  writer.add_normalizer("actor", agent.actor.normalizer());
  writer.add_module("critic", agent.critic);
  writer.add_module("target_critic", agent.target_critic);
  writer.save(file);
}

SacPolicy load_sac_policy(const std::filesystem::path& file) {
  if (!std::filesystem::is_regular_file(file))
    throw InputError(file.string() + ": no such policy checkpoint (train one with `offroad train sac`)");
  const nn::CheckpointReader reader(file);
  SacPolicy out;
  out.metadata = reader.metadata();
  const JsonField extra(out.metadata.extra, file.string(), "metadata.extra");
  if (!extra.is_object() || !extra.has("sac_network") || !extra.has("observation") || !reader.has_module("actor"))
    throw InputError(file.string() + ": not a SAC policy checkpoint (metadata.extra lacks sac_network or observation)");
  if (extra.has("role") && extra["role"].string() != "student")
    throw InputError(file.string() + ": holds a " + extra["role"].string() + " policy, but a student is needed");
  out.inputs = driving_observation_config_from_json(extra["observation"]);
  const SacNetworkConfig network = sac_network_config_from_json(extra["sac_network"]);
  out.actor = std::make_shared<SacActor>(student_layout(out.inputs), 2, network, 0);
  try {
    reader.load_module("actor", *out.actor);
    reader.load_normalizer("actor", out.actor->normalizer());
  } catch (const InputError& e) {
    const std::string what = e.what();
    throw InputError(what.rfind(file.string(), 0) == 0 ? what : file.string() + ": " + what);
  }
  return out;
}

}  // namespace offroad::learning
