#include "harness/evaluation.h"

#include "harness/decision_watchdog.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>

#include "core/json_reader.h"
#include "core/paths.h"
#include "core/random.h"
#include "core/run_folder.h"
#include "core/thread_pool.h"
#include "harness/mpi_shard.h"
#include "harness/plugins.h"
#include "harness/run_info.h"
#include "offroad/error.h"
#include "scenario/suite.h"
#include "terrain/generator.h"

namespace offroad {

namespace fs = std::filesystem;

namespace {

// One entry of a run's deterministic episode list: route-major, then repeats.
struct Job {
  int route_index;
  std::string route_id;
  uint64_t seed;
};

std::vector<Job> episode_list(const std::vector<std::string>& route_ids, int repeats, uint64_t seed) {
  std::vector<Job> jobs;
  for (size_t r = 0; r < route_ids.size(); ++r)
    for (int k = 0; k < repeats; ++k) jobs.push_back({static_cast<int>(r), route_ids[r], seed + static_cast<uint64_t>(k)});
  return jobs;
}

std::string hex64(uint64_t value) {
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(value));
  return text;
}

std::string episode_name(const Job& job) { return job.route_id + " seed " + std::to_string(job.seed); }

// Everything that decides an episode's outcome; two runs with equal options produce equal records.
nlohmann::json episode_options_json(const EpisodeOptions& options) {
  const WorldOptions& w = options.world;
  std::string vehicle = "models/vehicle.xml";
  if (!w.vehicle_mjcf.empty()) vehicle = "custom MJCF, FNV-1a " + hex64(hash_name(w.vehicle_mjcf.c_str()));
  return {{"control_dt", w.control_dt},
          {"physics_dt", w.physics_dt},
          {"stuck_time_s", w.stuck_time_s},
          {"stuck_progress_m", w.stuck_progress_m},
          {"rollover_angle", w.rollover_angle},
          {"damage_speed", w.damage_speed},
          {"visual_hfield_stride", w.visual_hfield_stride},
          {"vehicle", vehicle},
          {"decision_time_limit_s", options.decision_time_limit_s}};
}

nlohmann::json make_summary(const nlohmann::json& identity, const std::vector<EpisodeRecord>& records,
                            size_t episodes_expected, int jobs, const Metrics& metrics) {
  nlohmann::json s = {{"controller", identity["controller"]},
                      {"controller_config", identity["controller_config"]},
                      {"suite", identity["suite"]},
                      {"category", identity["category"]},
                      {"routes", identity["routes"]},
                      {"repeats", identity["repeats"]},
                      {"seed", identity["seed"]}};
  if (identity.contains("shard")) s["shard"] = identity["shard"];
  s["jobs"] = jobs;
  s["partial"] = records.size() < episodes_expected;
  s["episodes_done"] = records.size();
  s["episodes_expected"] = episodes_expected;
  s["metrics"] = to_json(metrics);
  s["run"] = run_info();
  return s;
}

// The episode list recorded in a run.json, read through the one JSON reader.
std::vector<Job> recorded_episode_list(const JsonField& identity) {
  std::vector<std::string> route_ids;
  const JsonField ids = identity["route_ids"];
  for (size_t i = 0; i < ids.size(); ++i) route_ids.push_back(ids.at(i).string());
  const int repeats = static_cast<int>(identity["repeats"].integer(1, 1 << 20));
  return episode_list(route_ids, repeats, identity["seed"].unsigned_integer());
}

using EpisodeKey = std::pair<int, uint64_t>;

std::map<EpisodeKey, size_t> index_episodes(const std::vector<Job>& jobs) {
  std::map<EpisodeKey, size_t> index;
  for (size_t j = 0; j < jobs.size(); ++j) index[{jobs[j].route_index, jobs[j].seed}] = j;
  return index;
}

// The job a recorded episode is, by identity (route index and seed, then route id and controller).
size_t match_record(const EpisodeRecord& record, const std::vector<Job>& jobs, const std::map<EpisodeKey, size_t>& index,
                    const std::string& controller, const std::string& where) {
  const auto it = index.find({record.route_index, record.seed});
  if (it == index.end())
    throw InputError(where + ": episode " + record.route + " (route_index " + std::to_string(record.route_index) +
                     ") seed " + std::to_string(record.seed) + " is not part of this run");
  const Job& job = jobs[it->second];
  if (record.route != job.route_id)
    throw InputError(where + ": route_index " + std::to_string(record.route_index) + " is route \"" + job.route_id +
                     "\" in this run, the record says \"" + record.route + "\"");
  if (record.controller != controller)
    throw InputError(where + ": controller \"" + record.controller + "\", this run's is \"" + controller + "\"");
  return it->second;
}

// A reset that throws InputError is a controller that cannot run at all (its checkpoint is missing,
// truncated or of the wrong role): one reset before the first episode turns that into one error
// instead of an episode's controller_error each. Other faults stay each episode's own.
void check_controller_starts(Controller& controller, const std::string& name, const World& world, uint64_t seed,
                             const WorldOptions& options) {
  EpisodeContext context;
  context.route = &world.route();
  context.terrain = &world.terrain();
  context.vehicle = world.vehicle_info();
  context.control_dt = options.control_dt;
  context.seed = seed;
  try {
    controller.reset(context);
  } catch (const InputError& e) {
    throw InputError("controller \"" + name + "\" cannot start: " + e.what());
  } catch (...) {
    // a fault of the episode, recorded as its controller_error
  }
}

}  // namespace

EvalResult run_evaluation(const EvalConfig& config, const ControllerRegistry& registry) {
  // validate everything up front: nothing runs and no file is touched on bad input
  if (config.repeats < 1) throw InputError("--repeats must be >= 1 (got " + std::to_string(config.repeats) + ")");
  if (config.jobs < 1) throw InputError("--jobs must be >= 1 (got " + std::to_string(config.jobs) + ")");
  if (config.routes == 0 || config.routes < -1)
    throw InputError("--routes must be >= 1 (got " + std::to_string(config.routes) + ")");
  if (config.shard.count < 1 || config.shard.index < 0 || config.shard.index >= config.shard.count)
    throw InputError("--shard " + config.shard.name() + ": expected i/N with 0 <= i < N");
  if (config.resume && config.out_dir.empty()) throw InputError("--resume needs the output folder of the run to continue");
  if (config.resume && config.overwrite) throw InputError("--resume and --overwrite: give one (continue the run, or replace it)");
  const fs::path run_file = config.out_dir / "run.json";
  nlohmann::json recorded_run;
  if (config.resume) {
    std::error_code ec;
    if (!fs::exists(run_file, ec))
      throw InputError("--resume " + config.out_dir.string() + ": no run.json there, so nothing to resume (not an "
                       "`offroad eval --out` folder, or one written before resume existed)");
    recorded_run = JsonDocument::load(run_file).json();
    const nlohmann::json* plugins = recorded_run.contains("run") ? &recorded_run["run"] : nullptr;
    require_recorded_controller(config.controller, registry,
                                plugins && plugins->is_object() ? plugins->value("plugins", nlohmann::json()) : nlohmann::json(),
                                run_file.string());
  }
  const auto probe_controller = registry.create(config.controller, config.controller_config);  // throws on bad name/config
  const Suite suite = load_suite(config.suite);
  const int n_routes = config.routes < 0 ? static_cast<int>(suite.routes.size()) : config.routes;
  if (n_routes > static_cast<int>(suite.routes.size()))
    throw InputError("--routes " + std::to_string(n_routes) + ": suite \"" + suite.name + "\" has only " +
                     std::to_string(suite.routes.size()) + " routes");
  const ProcessGroup group = process_group();
  if (group.size > 1 && !config.shard.whole())
    throw InputError("--shard " + config.shard.name() + " cannot be combined with mpirun: under MPI each rank is a shard");
  // under MPI each rank runs the shard of its rank; the files describe the whole run
  const Shard shard = group.size > 1 ? Shard{group.rank, group.size} : config.shard;
  const bool writes_files = !config.out_dir.empty() && group.rank == 0;
  if (writes_files && !config.resume && !config.overwrite) refuse_to_replace_run(config.out_dir, /*resumable=*/true);

  std::vector<std::string> route_ids;
  for (int r = 0; r < n_routes; ++r) route_ids.push_back(suite.routes[r].id);
  const std::vector<Job> jobs = episode_list(route_ids, config.repeats, config.seed);
  const std::string controller_name = probe_controller->name();
  nlohmann::json identity = {{"kind", "eval"},
                             {"controller", config.controller},
                             {"controller_config", probe_controller->parameters().values()},
                             {"suite", suite.name},
                             {"category", suite.category},
                             {"routes", n_routes},
                             {"route_ids", route_ids},
                             {"suite_fnv1a", hex64(hash_name(suite_to_json(suite).c_str()))},
                             {"repeats", config.repeats},
                             {"seed", config.seed},
                             {"episode", episode_options_json(config.episode)}};
  if (!config.shard.whole())
    identity["shard"] = {{"index", config.shard.index},
                         {"count", config.shard.count},
                         {"first_episode_index", config.first_episode_index}};
  auto owned = [&](size_t j) { return shard.contains(config.first_episode_index + j); };

  // what an interrupted run already recorded
  const fs::path episodes_path = config.out_dir / "episodes.jsonl";
  std::vector<std::optional<EpisodeRecord>> slots(jobs.size());
  if (config.resume) {
    check_same_run(recorded_run, identity, run_file.string());
    const EpisodeLog log = read_episode_log(episodes_path);
    const auto index = index_episodes(jobs);
    std::vector<int> line_of(jobs.size(), 0);
    for (size_t i = 0; i < log.records.size(); ++i) {
      const std::string where = episodes_path.string() + ":" + std::to_string(log.lines[i]);
      const size_t j = match_record(log.records[i], jobs, index, controller_name, where);
      if (!owned(j)) {
        // an MPI run's file holds every rank's episodes; each rank keeps its own
        if (group.size > 1) continue;
        throw InputError(where + ": episode " + episode_name(jobs[j]) + " is not in shard " + shard.name());
      }
      if (slots[j])
        throw InputError(where + ": episode " + episode_name(jobs[j]) + " is recorded twice (also on line " +
                         std::to_string(line_of[j]) + ")");
      slots[j] = log.records[i];
      line_of[j] = log.lines[i];
    }
    // a kill in the middle of a write left a partial last line: drop it before appending after it
    if (log.dropped_partial_line && writes_files) write_file_atomic(episodes_path, log.complete_text);
  }

  std::vector<size_t> todo;
  size_t expected = 0;
  for (size_t j = 0; j < jobs.size(); ++j) {
    if (!owned(j)) continue;
    ++expected;
    if (!slots[j]) todo.push_back(j);
  }
  const size_t already = expected - todo.size();

  // never more workers than episodes to run (--jobs 1000 for one episode starts one)
  ThreadPool pool(static_cast<int>(std::clamp<size_t>(todo.size(), 1, static_cast<size_t>(config.jobs))));
  std::vector<int> needed_routes;
  for (size_t j : todo)
    if (needed_routes.empty() || needed_routes.back() != jobs[j].route_index) needed_routes.push_back(jobs[j].route_index);
  std::vector<std::shared_ptr<const Terrain>> terrains(n_routes);
  pool.parallel_for(needed_routes.size(), [&](size_t i, int) {
    const int r = needed_routes[i];
    terrains[r] = std::make_shared<const Terrain>(generate_terrain(suite.routes[r].terrain));
  });
  // a vehicle model that does not compile is bad input, reported before anything runs; so is a
  // controller that cannot start at all (a missing or corrupt checkpoint)
  if (!needed_routes.empty()) {
    const Route& first = suite.routes[needed_routes[0]];
    World probe(first, terrains[needed_routes[0]], config.episode.world);
    const uint64_t seed = derive_seed(jobs[todo[0]].seed, {hash_name(first.id.c_str()), hash_name("controller")});
    check_controller_starts(*probe_controller, config.controller, probe, seed, config.episode.world);
  }

  std::optional<AppendFile> episodes_file;
  if (writes_files) {
    if (!config.resume) {
      // a replaced run's files go first, so an interrupted replacement never mixes two runs
      std::error_code ec;
      for (const char* name : {"run.json", "episodes.jsonl", "summary.json"}) fs::remove(config.out_dir / name, ec);
      nlohmann::json recorded = identity;
      recorded["run"] = run_info();
      write_file_atomic(run_file, recorded.dump(2) + "\n");
    }
    episodes_file.emplace(episodes_path, config.resume ? AppendFile::Mode::append : AppendFile::Mode::truncate);
  }

  EpisodeOptions episode_options = config.episode;
  if (config.stop) episode_options.abandon = &config.stop->abandon;
  std::mutex mutex;
  size_t finished = 0;
  const auto start = std::chrono::steady_clock::now();
  std::string fatal;  // TooManyStuckDecisions: the run stops, what finished is kept
  std::atomic<bool> fatal_stop{false};
  std::string write_error;  // a record that could not be written: the run stops, what is on disk is kept
  pool.parallel_for(todo.size(), [&](size_t t, int) {
    if (config.stop && config.stop->stop.load()) return;
    if (fatal_stop.load()) return;
    // counted for the interrupt handler's "waiting for N running episodes"
    struct Running {
      std::atomic<int>* count;
      explicit Running(std::atomic<int>* c) : count(c) {
        if (count) ++*count;
      }
      ~Running() {
        if (count) --*count;
      }
    } running(config.stop ? &config.stop->running : nullptr);
    const size_t j = todo[t];
    const Job& job = jobs[j];
    const Route& route = suite.routes[job.route_index];
    EpisodeRecord record;
    // the world itself failed (e.g. a model that does not compile): record it, keep the run going
    auto world_failed = [&](const std::string& detail) {
      record = EpisodeRecord{};
      record.route = route.id;
      record.category = route.category;
      record.controller = controller_name;
      record.seed = job.seed;
      record.route_length_m = route.length();
      record.outcome = Outcome::sim_unstable;
      record.detail = detail;
    };
    try {
      std::shared_ptr<Controller> controller = registry.create(config.controller, config.controller_config);
      record = run_episode(route, terrains[job.route_index], controller, job.seed, episode_options);
    } catch (const EpisodeAbandoned&) {
      return;  // a second interrupt: not recorded, a resume runs it again
    } catch (const TooManyStuckDecisions& e) {
      std::lock_guard lock(mutex);
      if (fatal.empty()) fatal = e.what();
      fatal_stop = true;
      return;  // not recorded: a resume runs it again
    } catch (const std::exception& e) {
      world_failed(e.what());
    } catch (...) {
      world_failed("unknown exception (not derived from std::exception)");
    }
    record.suite = suite.name;
    record.route_index = job.route_index;
    std::lock_guard lock(mutex);
    if (!write_error.empty()) return;
    if (episodes_file) {
      try {
        episodes_file->write(to_json(record).dump() + "\n");
        episodes_file->sync();
      } catch (const InputError& e) {
        write_error = e.what();
        fatal_stop = true;
        return;
      }
    }
    ++finished;
    if (config.progress) {
      const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const double eta = elapsed / finished * (todo.size() - finished);
      std::fprintf(stderr, "[%zu/%zu] %s %s seed %llu: %s (completion %.2f, %.1f m/s)  eta %.0fs\n", already + finished,
                   expected, config.controller.c_str(), route.id.c_str(), static_cast<unsigned long long>(job.seed),
                   outcome_name(record.outcome), record.completion, record.mean_speed, eta);
    }
    if (config.on_episode) config.on_episode(record);
    slots[j] = std::move(record);
  });
  if (episodes_file && write_error.empty()) {
    try {
      episodes_file->close();
    } catch (const InputError& e) {
      write_error = e.what();
    }
  }
  if (!write_error.empty()) {
    size_t kept = 0;
    for (const auto& slot : slots) kept += slot.has_value();
    throw InputError(write_error + "; the run stopped with " + std::to_string(kept) + " episodes recorded in " +
                     episodes_path.string() + " (free space, then continue with --resume " + config.out_dir.string() +
                     ")");
  }

  EvalResult result;
  if (group.size > 1) {
    std::vector<std::string> mine;
    for (size_t j = 0; j < jobs.size(); ++j)
      if (slots[j]) mine.push_back(to_json(*slots[j]).dump());
    const std::vector<std::string> all = gather_lines_at_root(mine);
    if (group.rank != 0) {
      result.secondary_rank = true;
    } else {
      const auto index = index_episodes(jobs);
      for (size_t i = 0; i < all.size(); ++i) {
        const std::string where = "record " + std::to_string(i) + " gathered from the MPI ranks";
        const EpisodeRecord record = record_from_json(JsonDocument::parse(all[i], where).json(), where);
        slots[match_record(record, jobs, index, controller_name, where)] = record;
      }
      expected = jobs.size();
    }
  }
  for (auto& slot : slots)
    if (slot) result.records.push_back(std::move(*slot));
  result.episodes_expected = static_cast<int>(expected);
  result.partial = result.records.size() < expected;
  result.metrics = compute_metrics(result.records);
  result.summary = make_summary(identity, result.records, expected, config.jobs, result.metrics);
  if (writes_files) {
    // the final file is in episode-list order whatever order the episodes finished in
    write_episode_log(episodes_path, result.records);
    write_file_atomic(config.out_dir / "summary.json", result.summary.dump(2) + "\n");
  }
  if (!fatal.empty())
    throw TooManyStuckDecisions(config.controller + ": " + fatal + " (" + std::to_string(result.records.size()) +
                             " finished episodes kept" +
                             (writes_files ? " in " + episodes_path.string() + "; --resume continues" : std::string()) + ")");
  return result;
}

EvalResult merge_evaluations(const fs::path& out, const std::vector<fs::path>& shard_dirs) {
  if (shard_dirs.empty()) throw InputError("merge: give the output folders of the shards to merge");
  std::vector<nlohmann::json> identities;
  for (const auto& dir : shard_dirs) {
    nlohmann::json identity = JsonDocument::load(dir / "run.json").json();
    if (!identity.is_object() || identity.value("kind", "") != "eval")
      throw InputError((dir / "run.json").string() + ": not the run.json of an `offroad eval` folder");
    identity.erase("shard");
    identities.push_back(std::move(identity));
  }
  nlohmann::json identity = identities[0];
  identity.erase("run");
  for (size_t i = 1; i < identities.size(); ++i) {
    nlohmann::json other = identities[i];
    other.erase("run");
    const std::string field = first_difference(other, identity);
    if (!field.empty())
      throw InputError((shard_dirs[i] / "run.json").string() + ": not the same run as " + shard_dirs[0].string() +
                       " (they differ in " + (field == "." ? std::string("everything") : field) + ")");
  }
  const std::vector<Job> jobs = recorded_episode_list(JsonField(identity, (shard_dirs[0] / "run.json").string(), ""));
  const auto index = index_episodes(jobs);
  // records carry the controller instance's name(), which run.json does not: every record must agree
  std::string controller;
  std::vector<std::optional<EpisodeRecord>> slots(jobs.size());
  std::vector<std::string> recorded_at(jobs.size());
  int jobs_total = 0;
  for (const auto& dir : shard_dirs) {
    const fs::path file = dir / "episodes.jsonl";
    const EpisodeLog log = read_episode_log(file);
    for (size_t i = 0; i < log.records.size(); ++i) {
      const std::string where = file.string() + ":" + std::to_string(log.lines[i]);
      if (controller.empty()) controller = log.records[i].controller;
      const size_t j = match_record(log.records[i], jobs, index, controller, where);
      if (slots[j])
        throw InputError("merge: episode " + episode_name(jobs[j]) + " is recorded twice, at " + recorded_at[j] +
                         " and at " + where);
      slots[j] = log.records[i];
      recorded_at[j] = where;
    }
    const fs::path summary_file = dir / "summary.json";
    std::error_code ec;
    if (fs::exists(summary_file, ec))
      jobs_total += static_cast<int>(JsonDocument::load(summary_file).root().integer_or("jobs", 0, 0, 1 << 20));
  }
  std::vector<std::string> missing;
  for (size_t j = 0; j < jobs.size(); ++j)
    if (!slots[j]) missing.push_back(episode_name(jobs[j]));
  if (!missing.empty()) {
    std::string names;
    for (size_t i = 0; i < std::min<size_t>(missing.size(), 5); ++i) names += (i ? ", " : "") + missing[i];
    if (missing.size() > 5) names += ", ...";
    throw InputError("merge: " + std::to_string(missing.size()) + " of " + std::to_string(jobs.size()) +
                     " episodes are missing (" + names + "); give every shard's folder, and resume interrupted "
                     "shards with --resume first");
  }
  EvalResult result;
  for (auto& slot : slots) result.records.push_back(std::move(*slot));
  result.episodes_expected = static_cast<int>(jobs.size());
  result.metrics = compute_metrics(result.records);
  result.summary = make_summary(identity, result.records, jobs.size(), std::max(jobs_total, 1), result.metrics);
  nlohmann::json recorded = identity;
  recorded["run"] = run_info();
  write_file_atomic(out / "run.json", recorded.dump(2) + "\n");
  write_episode_log(out / "episodes.jsonl", result.records);
  write_file_atomic(out / "summary.json", result.summary.dump(2) + "\n");
  return result;
}

std::string format_metrics_table(const std::vector<std::pair<std::string, Metrics>>& rows) {
  std::ostringstream os;
  auto cell = [](const Estimate& e, int precision) {
    std::ostringstream c;
    c << std::fixed << std::setprecision(precision) << e.mean << " [" << e.low << ", " << e.high << "]";
    return c.str();
  };
  size_t name_width = 10;
  for (const auto& [name, m] : rows) name_width = std::max(name_width, name.size());
  const auto& specs = metric_specs();
  os << std::left << std::setw(static_cast<int>(name_width)) << "row";
  for (const MetricSpec& spec : specs) os << "  " << std::setw(spec.text_width) << spec.text_header;
  os << "  episodes\n";
  for (const auto& [name, m] : rows) {
    os << std::left << std::setw(static_cast<int>(name_width)) << name;
    for (size_t i = 0; i < specs.size(); ++i)
      os << "  " << std::setw(specs[i].text_width) << cell(m.estimates.at(i), specs[i].text_precision);
    os << "  " << m.episodes << "\n";
  }
  return os.str();
}

}  // namespace offroad
