// Network checkpoints (nn/checkpoint.h), and what a loader does next: rebuild each module
// from its stored architecture, load its tensors, load the normalisers.
//
// The first input byte picks how the rest becomes a file. Even: the rest is the file, as is. Odd:
// the rest is "<header JSON>\0<parameter bytes>", assembled with the right magic and header length
// (and, with bit 1 set, the right checksum), so that mutations reach the tensor table and the
// architecture instead of all stopping at the length prefix or the checksum.
#include "fuzz_target.h"

#include <cstdio>
#include <optional>
#include <stdexcept>

#include "core/json_reader.h"
#include "rl/actor_critic.h"
#include "rl/sac.h"
#include "learning/driving_observation.h"
#include "nn/checkpoint.h"
#include "nn/layers.h"
#include "offroad/error.h"

namespace offroad::fuzz::checkpoint {

namespace {
// A model bigger than this is not rebuilt: the reader accepts any architecture of valid layer
// sizes, and allocating one of millions of parameters per input would only measure malloc.
constexpr long kMaxRebuiltParameters = 1 << 16;

std::string le64(uint64_t v) {
  std::string out;
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
  return out;
}

std::string fnv1a64_hex(const std::string& bytes) {
  uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : bytes) h = (h ^ c) * 1099511628211ULL;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::string assemble(const std::string& rest, bool fix_checksum) {
  const size_t split = rest.find('\0');
  std::string header = rest.substr(0, split);
  const std::string blob = split == std::string::npos ? std::string() : rest.substr(split + 1);
  if (fix_checksum) {
    try {
      nlohmann::json j = JsonDocument::parse(header, "fuzz.ckpt header").json();
      if (j.is_object() && j.contains("blob") && j["blob"].is_object()) {
        j["blob"]["fnv1a64"] = fnv1a64_hex(blob);
        header = j.dump();
      }
    } catch (const InputError&) {
      // not JSON: the reader gets the text as it is
    }
  }
  return "OFRDNNCK" + le64(header.size()) + header + blob;
}

void use(const nn::CheckpointReader& reader) {
  // a driving policy's configs (load_driving_policy reads them before it builds the network)
  const nn::TrainingMetadata metadata = reader.metadata();
  const JsonField extra(metadata.extra, "fuzz.ckpt", "metadata.extra");
  if (extra.is_object()) {
    try {
      if (extra.has("observation")) learning::validate(learning::driving_observation_config_from_json(extra["observation"]));
    } catch (const InputError&) {
    }
    // the network config of either policy kind (rl::policy_from_checkpoint picks one by the module)
    try {
      if (extra.has("network")) rl::actor_critic_config_from_json(extra["network"]);
    } catch (const InputError&) {
    }
    try {
      if (extra.has("network")) rl::sac_network_config_from_json(extra["network"]);
    } catch (const InputError&) {
    }
  }
  for (const std::string& name : reader.module_names()) {
    std::unique_ptr<nn::Layer> layer;
    try {
      const JsonField description(reader.architecture(name), "fuzz.ckpt", "modules." + name + ".architecture");
      layer = nn::layer_from_description(description);
    } catch (const InputError&) {
      continue;
    }
    if (layer->parameter_count() > kMaxRebuiltParameters) continue;
    try {
      reader.load_module(name, *layer);
    } catch (const InputError&) {
    }
  }
  for (const std::string& name : reader.normalizer_names()) {
    for (int size : {1, 2, 3, 8}) {
      nn::RunningNormalizer normalizer(size);
      try {
        reader.load_normalizer(name, normalizer);
      } catch (const InputError&) {
      }
    }
  }
}
}  // namespace

int fuzz_one(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string rest = text_of(data + 1, size - 1);
  const std::string bytes = (data[0] & 1) ? assemble(rest, data[0] & 2) : rest;
  std::optional<nn::CheckpointReader> reader;
  try {
    reader.emplace(bytes, "fuzz.ckpt");
  } catch (const InputError&) {
    return 0;
  }
  use(*reader);
  return 0;
}

}  // namespace offroad::fuzz::checkpoint

OFFROAD_FUZZ_ENTRY(checkpoint)
