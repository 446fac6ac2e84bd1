#include "harness/run_store.h"

#include <system_error>

#include "core/paths.h"
#include "harness/run_info.h"
#include "offroad/error.h"

namespace offroad {

namespace fs = std::filesystem;

const RunKind& eval_run_kind() {
  static const RunKind kind{"eval", "run.json", "offroad eval", "run",
                            " (not an `offroad eval --out` folder, or one written before resume existed)",
                            {"episodes.jsonl", "summary.json"}};
  return kind;
}

const RunKind& table_run_kind() {
  // a table's records live in its row runs, each an evaluation folder that its own run replaces
  static const RunKind kind{"table", "table_run.json", "offroad table", "table", "", {}};
  return kind;
}

RunStore::RunStore(const RunKind& kind, fs::path folder) : kind_(kind), folder_(std::move(folder)) {}

nlohmann::json RunStore::resumed_identity() const {
  std::error_code ec;
  if (!fs::exists(identity_file(), ec))
    throw InputError("--resume " + folder_.string() + ": no " + kind_.file + " there, so nothing to resume" +
                     kind_.resume_hint);
  return JsonDocument::load(identity_file()).json();
}

nlohmann::json RunStore::recorded_plugins(const nlohmann::json& recorded) {
  const nlohmann::json* info = recorded.contains("run") ? &recorded["run"] : nullptr;
  return info && info->is_object() ? info->value("plugins", nlohmann::json()) : nlohmann::json();
}

void RunStore::check_resumes(const nlohmann::json& recorded, const nlohmann::json& identity) const {
  check_same_run(recorded, identity, identity_file().string());
}

void RunStore::start(const nlohmann::json& identity) const {
  std::error_code ec;
  fs::remove(identity_file(), ec);
  for (const std::string& name : kind_.replaced) fs::remove(folder_ / name, ec);
  nlohmann::json recorded = identity;
  recorded["run"] = run_info();
  write_file_atomic(identity_file(), recorded.dump(2) + "\n");
}

nlohmann::json shards_identity(const RunKind& kind, const std::vector<fs::path>& shard_dirs) {
  if (shard_dirs.empty()) throw InputError("merge: give the output folders of the shards to merge");
  std::vector<nlohmann::json> identities;
  for (const auto& dir : shard_dirs) {
    const fs::path file = dir / kind.file;
    nlohmann::json identity = JsonDocument::load(file).json();
    if (!identity.is_object() || identity.value("kind", "") != kind.kind)
      throw InputError(file.string() + ": not the " + kind.file + " of an `" + kind.command + "` folder");
    identity.erase("shard");
    identity.erase("run");
    identities.push_back(std::move(identity));
  }
  for (size_t i = 1; i < identities.size(); ++i) {
    const std::string field = first_difference(identities[i], identities[0]);
    if (!field.empty())
      throw InputError((shard_dirs[i] / kind.file).string() + ": not the same " + kind.noun + " as " +
                       shard_dirs[0].string() + " (they differ in " +
                       (field == "." ? std::string("everything") : field) + ")");
  }
  return identities[0];
}

std::string EpisodeJob::name() const { return route_id + " seed " + std::to_string(seed); }

EpisodeList::EpisodeList(const std::vector<std::string>& route_ids, int repeats, uint64_t seed) {
  for (size_t r = 0; r < route_ids.size(); ++r)
    for (int k = 0; k < repeats; ++k) {
      index_[{static_cast<int>(r), seed + static_cast<uint64_t>(k)}] = jobs_.size();
      jobs_.push_back({static_cast<int>(r), route_ids[r], seed + static_cast<uint64_t>(k)});
    }
}

EpisodeList EpisodeList::recorded(const JsonField& identity) {
  std::vector<std::string> route_ids;
  const JsonField ids = identity["route_ids"];
  for (size_t i = 0; i < ids.size(); ++i) route_ids.push_back(ids.at(i).string());
  const int repeats = static_cast<int>(identity["repeats"].integer(1, 1 << 20));
  return EpisodeList(route_ids, repeats, identity["seed"].unsigned_integer());
}

size_t EpisodeList::match(const EpisodeRecord& record, const std::string& controller, const std::string& where) const {
  const auto it = index_.find({record.route_index, record.seed});
  if (it == index_.end())
    throw InputError(where + ": episode " + record.route + " (route_index " + std::to_string(record.route_index) +
                     ") seed " + std::to_string(record.seed) + " is not part of this run");
  const EpisodeJob& job = jobs_[it->second];
  if (record.route != job.route_id)
    throw InputError(where + ": route_index " + std::to_string(record.route_index) + " is route \"" + job.route_id +
                     "\" in this run, the record says \"" + record.route + "\"");
  if (record.controller != controller)
    throw InputError(where + ": controller \"" + record.controller + "\", this run's is \"" + controller + "\"");
  return it->second;
}

RecordedEpisodes::RecordedEpisodes(const EpisodeList& episodes)
    : episodes_(episodes), slots_(episodes.size()), recorded_at_(episodes.size()), line_of_(episodes.size(), 0) {}

EpisodeLog RecordedEpisodes::read(const fs::path& file, std::optional<std::string>& controller, Twice twice,
                                  const std::function<bool(size_t j, const std::string& where)>& take) {
  EpisodeLog log = read_episode_log(file);
  for (size_t i = 0; i < log.records.size(); ++i) {
    const std::string where = file.string() + ":" + std::to_string(log.lines[i]);
    if (!controller) controller = log.records[i].controller;
    const size_t j = episodes_.match(log.records[i], *controller, where);
    if (take && !take(j, where)) continue;
    if (slots_[j]) {
      const std::string name = episodes_[j].name();
      throw InputError(twice == Twice::in_the_run
                           ? where + ": episode " + name + " is recorded twice (also on line " +
                                 std::to_string(line_of_[j]) + ")"
                           : "merge: episode " + name + " is recorded twice, at " + recorded_at_[j] + " and at " + where);
    }
    slots_[j] = log.records[i];
    recorded_at_[j] = where;
    line_of_[j] = log.lines[i];
  }
  return log;
}

size_t RecordedEpisodes::count() const {
  size_t n = 0;
  for (const auto& slot : slots_) n += slot.has_value();
  return n;
}

std::vector<std::string> RecordedEpisodes::missing() const {
  std::vector<std::string> names;
  for (size_t j = 0; j < slots_.size(); ++j)
    if (!slots_[j]) names.push_back(episodes_[j].name());
  return names;
}

std::vector<EpisodeRecord> RecordedEpisodes::take_all() {
  std::vector<EpisodeRecord> records;
  for (auto& slot : slots_)
    if (slot) {
      records.push_back(std::move(*slot));
      slot.reset();
    }
  return records;
}

}  // namespace offroad
