// Network checkpoints: one versioned file holding named modules (their architecture and parameter
// values), named observation normalisers and the training metadata.
//
// File layout (all integers little-endian):
//   8 bytes   magic "OFRDNNCK"
//   8 bytes   header length H (uint64)
//   H bytes   JSON header: {"format": "offroad-nn-checkpoint", "format_version": 1, "metadata": {...},
//             "modules": {name: {"architecture": describe(), "tensors": [{"name", "shape": [rows,
//             cols], "offset"}]}}, "normalizers": {name: {...}}, "blob": {"floats", "fnv1a64"}}
//   4*floats  parameter values, float32 little-endian, each tensor column-major at its offset
// Raw floats keep files small, loads fast and reloaded outputs bit-identical; the checksum and the
// sizes in the header turn a truncated or corrupted file into an InputError, never a crash.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nn/module.h"
#include "nn/normalizer.h"

namespace offroad::nn {

/// The format version this build writes and the only one it reads.
inline constexpr int kCheckpointFormatVersion = 1;

/// Who trained the networks, how and when.
struct TrainingMetadata {
  std::string method;        ///< e.g. "tadpo", "ppo", "bc"
  uint64_t seed = 0;
  long long steps = 0;       ///< environment steps trained
  std::string git_revision;  ///< empty: default_git_revision() is written
  std::string date;          ///< UTC ISO-8601; empty: the time of writing
  nlohmann::json extra = nlohmann::json::object();  ///< anything else (hyperparameters, ...)
};

/// The revision of the source tree at configure time (`git describe --always --dirty`), or "unknown".
std::string default_git_revision();
/// The current UTC time as "YYYY-MM-DDTHH:MM:SSZ".
std::string utc_timestamp();

/// Collects modules and normalisers, then writes one checkpoint file.
class CheckpointWriter {
 public:
  explicit CheckpointWriter(TrainingMetadata metadata);
  /// Records the module's architecture and copies its current parameter values.
  void add_module(const std::string& name, const Module& module);
  void add_normalizer(const std::string& name, const RunningNormalizer& normalizer);
  /// The file's bytes.
  std::string serialize() const;
  /// Writes atomically (write_file_atomic): a reader never sees a half-written checkpoint.
  void save(const std::filesystem::path& file) const;

 private:
  TrainingMetadata metadata_;
  nlohmann::json modules_ = nlohmann::json::object();
  nlohmann::json normalizers_ = nlohmann::json::object();
  std::vector<float> blob_;
};

/// A parsed, validated checkpoint. Every failure is an InputError naming the file.
class CheckpointReader {
 public:
  /// Reads and validates the file (magic, format version, sizes, checksum, tensor table).
  explicit CheckpointReader(const std::filesystem::path& file);
  /// The same from bytes in memory; `name` stands for the file in messages.
  CheckpointReader(std::string bytes, std::string name);

  const TrainingMetadata& metadata() const { return metadata_; }
  std::vector<std::string> module_names() const;
  std::vector<std::string> normalizer_names() const;
  bool has_module(const std::string& name) const;
  /// The stored describe() of a module (e.g. for layer_from_description).
  const nlohmann::json& architecture(const std::string& module) const;
  /// Copies the stored values into `into`, after checking that the architecture and every tensor's
  /// name and shape match it; the InputError lists every mismatch (missing, extra, wrong shape).
  void load_module(const std::string& name, Module& into) const;
  /// Replaces the normaliser's statistics with the stored ones.
  void load_normalizer(const std::string& name, RunningNormalizer& into) const;

 private:
  struct TensorEntry {
    long long rows, cols, offset;
  };
  struct ModuleEntry {
    nlohmann::json architecture;
    std::vector<std::pair<std::string, TensorEntry>> tensors;
  };
  void parse(const std::string& bytes);
  const ModuleEntry& module_entry(const std::string& name) const;
  [[noreturn]] void fail(const std::string& message) const;

  std::string name_;
  nlohmann::json header_;
  TrainingMetadata metadata_;
  std::map<std::string, ModuleEntry> modules_;
  std::map<std::string, nlohmann::json> normalizers_;
  std::vector<float> blob_;
};

}  // namespace offroad::nn
