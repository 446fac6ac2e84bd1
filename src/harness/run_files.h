// What an evaluation leaves in its output folder, and how it is read back: run.json (which run this
// is), episodes.jsonl (one record per finished episode) and summary.json (metrics). Resume, shards and
// merge are built on these three files (docs/scaling.md).
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "harness/episode.h"

namespace offroad {

/// One slice of a run's deterministic episode list: episode k belongs to shard k mod count.
struct Shard {
  int index = 0;
  int count = 1;
  bool contains(size_t episode) const { return static_cast<int>(episode % static_cast<size_t>(count)) == index; }
  bool whole() const { return count == 1; }
  std::string name() const { return std::to_string(index) + "/" + std::to_string(count); }
};

/// Parses "i/N" (0 <= i < N, N >= 1). Throws InputError naming `option` and the text.
Shard parse_shard(const std::string& text, const std::string& option = "--shard");

/// Records read back from an episodes.jsonl.
struct EpisodeLog {
  std::vector<EpisodeRecord> records;  ///< in file order
  std::vector<int> lines;              ///< the line each record came from (1-based)
  /// The file ended in a partial line (a process killed while writing it); it was dropped.
  bool dropped_partial_line = false;
  /// The text of the complete lines (what the file should hold once the partial line is dropped).
  std::string complete_text;
};

/// Parses episodes.jsonl text through the one JSON reader. A last line without its newline is a
/// write cut short and is dropped; any other malformed line throws InputError naming `name`:line.
EpisodeLog parse_episode_log(const std::string& text, const std::string& name);
/// Reads `file` (missing: an empty log).
EpisodeLog read_episode_log(const std::filesystem::path& file);

/// The path of the first field where `a` and `b` differ ("" if equal), e.g. "controller_config.gain".
std::string first_difference(const nlohmann::json& a, const nlohmann::json& b);

/// Throws InputError if the run recorded in `recorded_file` (its identity, without "run") is not
/// `wanted`: "<file>: recorded run has <field> = X, this command has Y".
void check_same_run(const nlohmann::json& recorded, const nlohmann::json& wanted, const std::string& recorded_file);

/// Writes records to `file` atomically, one to_json line each, in the order given.
void write_episode_log(const std::filesystem::path& file, const std::vector<EpisodeRecord>& records);

}  // namespace offroad
