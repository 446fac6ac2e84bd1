// The one run store of `offroad eval` and `offroad table`: a run's folder, what identifies the run in
// it (run.json or table_run.json), continuing it (--resume), replacing it (--overwrite), the shards'
// common identity (`offroad merge`), and the episode list whose records (episodes.jsonl, the file
// format of harness/run_files.h) a resumed run and a merge both read back through RecordedEpisodes.
// A table keeps one evaluation folder per (row, seed, suite), so its records go through the same
// path as an evaluation's (docs/scaling.md).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/json_reader.h"
#include "harness/episode.h"
#include "harness/run_files.h"

namespace offroad {

/// What differs between the folder of an evaluation and that of a table.
struct RunKind {
  std::string kind;         ///< the identity's "kind": "eval" or "table"
  std::string file;         ///< the identity file: "run.json" or "table_run.json"
  std::string command;      ///< "offroad eval" or "offroad table", in messages
  std::string noun;         ///< "run" or "table": "not the same <noun> as"
  std::string resume_hint;  ///< appended to the message of a --resume folder without the file
  /// The files a new run removes before it records its identity, so that an interrupted
  /// replacement never mixes two runs.
  std::vector<std::string> replaced;
};
const RunKind& eval_run_kind();
const RunKind& table_run_kind();

/// A run's folder: its identity file, for a new run, a resumed one or a merge.
class RunStore {
 public:
  RunStore(const RunKind& kind, std::filesystem::path folder);
  const std::filesystem::path& folder() const { return folder_; }
  std::filesystem::path identity_file() const { return folder_ / kind_.file; }

  /// The identity recorded by the run --resume continues. Throws InputError "--resume <folder>: no
  /// <file> there, so nothing to resume" (and the kind's hint) when the folder has none.
  nlohmann::json resumed_identity() const;
  /// The plugins that `recorded` (an identity file's contents) says the run had loaded, or null.
  static nlohmann::json recorded_plugins(const nlohmann::json& recorded);
  /// Throws InputError naming the identity file and the first differing field when `recorded` is not
  /// the run `identity` describes (check_same_run).
  void check_resumes(const nlohmann::json& recorded, const nlohmann::json& identity) const;
  /// Starts a new run in the folder: removes the kind's replaced files and records `identity` with
  /// this process's run information (run_info) as the identity file.
  void start(const nlohmann::json& identity) const;

 private:
  const RunKind& kind_;
  std::filesystem::path folder_;
};

/// The identity the shards of one run share, without "shard" and "run". Throws InputError naming a
/// shard's identity file when it is not of this kind, or when it is not the same run as the first
/// shard's (naming the first differing field).
nlohmann::json shards_identity(const RunKind& kind, const std::vector<std::filesystem::path>& shard_dirs);

/// One episode of a run: its route (by index in the run and by id) and its seed.
struct EpisodeJob {
  int route_index = 0;
  std::string route_id;
  uint64_t seed = 0;
  /// "<route id> seed <seed>", as messages name an episode.
  std::string name() const;
};

/// A run's deterministic episode list: route-major, then the repeats' seeds seed, seed+1, ...
class EpisodeList {
 public:
  EpisodeList(const std::vector<std::string>& route_ids, int repeats, uint64_t seed);
  /// The list an identity file records (its "route_ids", "repeats" and "seed").
  static EpisodeList recorded(const JsonField& identity);

  size_t size() const { return jobs_.size(); }
  const EpisodeJob& operator[](size_t j) const { return jobs_[j]; }
  /// The episode `record` is, by route index and seed, then checked by route id and `controller`.
  /// Throws InputError at `where` when the record is no episode of this list or disagrees with it.
  size_t match(const EpisodeRecord& record, const std::string& controller, const std::string& where) const;

 private:
  std::vector<EpisodeJob> jobs_;
  std::map<std::pair<int, uint64_t>, size_t> index_;
};

/// The records found so far for the episodes of a list, at most one each: what a resumed run keeps
/// from its own episodes.jsonl and what a merge gathers from its shards' files.
class RecordedEpisodes {
 public:
  explicit RecordedEpisodes(const EpisodeList& episodes);

  /// How a second record of one episode is reported: as a line of the one file being resumed, or as
  /// a record in two of the shards being merged.
  enum class Twice { in_the_run, across_shards };
  /// Places every record of the episodes.jsonl `file` in its episode's slot. Each must be an
  /// episode of the list (EpisodeList::match) of `controller`; an unset `controller` is set to the
  /// first record's (an identity file does not name the controller instance), which then holds for
  /// the rest and the next files. `take(j, where)` decides whether the run keeps
  /// episode j (false: the record is skipped; it may throw). A second record of an episode throws
  /// InputError naming both places. Returns the file as read (for its partial last line).
  EpisodeLog read(const std::filesystem::path& file, std::optional<std::string>& controller, Twice twice,
                  const std::function<bool(size_t j, const std::string& where)>& take = {});

  bool has(size_t j) const { return slots_[j].has_value(); }
  const std::optional<EpisodeRecord>& slot(size_t j) const { return slots_[j]; }
  /// Places `record` as episode j (a record just run, or gathered from the other MPI ranks).
  void set(size_t j, EpisodeRecord record) { slots_[j] = std::move(record); }
  size_t count() const;
  /// The names of the episodes without a record, in list order.
  std::vector<std::string> missing() const;
  /// The records in episode-list order (the slots are left empty).
  std::vector<EpisodeRecord> take_all();

 private:
  const EpisodeList& episodes_;
  std::vector<std::optional<EpisodeRecord>> slots_;
  std::vector<std::string> recorded_at_;  ///< "<file>:<line>" of each slot's record
  std::vector<int> line_of_;              ///< and its line
};

}  // namespace offroad
