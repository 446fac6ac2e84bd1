#include "harness/evaluation.h"

#include "harness/decision_watchdog.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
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
#include "harness/run_store.h"
#include "offroad/error.h"
#include "scenario/suite.h"
#include "terrain/generator.h"

namespace offroad {

namespace fs = std::filesystem;

namespace {

std::string hex64(uint64_t value) {
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(value));
  return text;
}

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
          {"depth_source", depth_source_name(w.depth_source)},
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
  const RunStore store(eval_run_kind(), config.out_dir);
  nlohmann::json recorded_run;
  if (config.resume) {
    recorded_run = store.resumed_identity();
    require_recorded_controller(config.controller, registry, RunStore::recorded_plugins(recorded_run),
                                store.identity_file().string());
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
  const EpisodeList jobs(route_ids, config.repeats, config.seed);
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
  RecordedEpisodes recorded(jobs);
  if (config.resume) {
    store.check_resumes(recorded_run, identity);
    std::optional<std::string> controller = controller_name;
    const EpisodeLog log = recorded.read(episodes_path, controller, RecordedEpisodes::Twice::in_the_run,
                                         [&](size_t j, const std::string& where) {
                                           if (owned(j)) return true;
                                           // an MPI run's file holds every rank's episodes; each rank keeps its own
                                           if (group.size > 1) return false;
                                           throw InputError(where + ": episode " + jobs[j].name() +
                                                            " is not in shard " + shard.name());
                                         });
    // a kill in the middle of a write left a partial last line: drop it before appending after it
    if (log.dropped_partial_line && writes_files) write_file_atomic(episodes_path, log.complete_text);
  }

  std::vector<size_t> todo;
  size_t expected = 0;
  for (size_t j = 0; j < jobs.size(); ++j) {
    if (!owned(j)) continue;
    ++expected;
    if (!recorded.has(j)) todo.push_back(j);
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
    if (!config.resume) store.start(identity);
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
    const EpisodeJob& job = jobs[j];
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
    recorded.set(j, std::move(record));
  });
  if (episodes_file && write_error.empty()) {
    try {
      episodes_file->close();
    } catch (const InputError& e) {
      write_error = e.what();
    }
  }
  if (!write_error.empty()) {
    throw InputError(write_error + "; the run stopped with " + std::to_string(recorded.count()) + " episodes recorded in " +
                     episodes_path.string() + " (free space, then continue with --resume " + config.out_dir.string() +
                     ")");
  }

  EvalResult result;
  if (group.size > 1) {
    std::vector<std::string> mine;
    for (size_t j = 0; j < jobs.size(); ++j)
      if (recorded.has(j)) mine.push_back(to_json(*recorded.slot(j)).dump());
    const std::vector<std::string> all = gather_lines_at_root(mine);
    if (group.rank != 0) {
      result.secondary_rank = true;
    } else {
      for (size_t i = 0; i < all.size(); ++i) {
        const std::string where = "record " + std::to_string(i) + " gathered from the MPI ranks";
        EpisodeRecord record = record_from_json(JsonDocument::parse(all[i], where).json(), where);
        const size_t j = jobs.match(record, controller_name, where);
        recorded.set(j, std::move(record));
      }
      expected = jobs.size();
    }
  }
  result.records = recorded.take_all();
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
  const nlohmann::json identity = shards_identity(eval_run_kind(), shard_dirs);
  const EpisodeList jobs =
      EpisodeList::recorded(JsonField(identity, (shard_dirs[0] / eval_run_kind().file).string(), ""));
  RecordedEpisodes recorded(jobs);
  // records carry the controller instance's name(), which run.json does not: every record must agree
  std::optional<std::string> controller;
  int jobs_total = 0;
  for (const auto& dir : shard_dirs) {
    recorded.read(dir / "episodes.jsonl", controller, RecordedEpisodes::Twice::across_shards);
    const fs::path summary_file = dir / "summary.json";
    std::error_code ec;
    if (fs::exists(summary_file, ec))
      jobs_total += static_cast<int>(JsonDocument::load(summary_file).root().integer_or("jobs", 0, 0, 1 << 20));
  }
  const std::vector<std::string> missing = recorded.missing();
  if (!missing.empty()) {
    std::string names;
    for (size_t i = 0; i < std::min<size_t>(missing.size(), 5); ++i) names += (i ? ", " : "") + missing[i];
    if (missing.size() > 5) names += ", ...";
    throw InputError("merge: " + std::to_string(missing.size()) + " of " + std::to_string(jobs.size()) +
                     " episodes are missing (" + names + "); give every shard's folder, and resume interrupted "
                     "shards with --resume first");
  }
  EvalResult result;
  result.records = recorded.take_all();
  result.episodes_expected = static_cast<int>(jobs.size());
  result.metrics = compute_metrics(result.records);
  result.summary = make_summary(identity, result.records, jobs.size(), std::max(jobs_total, 1), result.metrics);
  RunStore(eval_run_kind(), out).start(identity);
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
