#include "harness/evaluation.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <mutex>
#include <sstream>

#include "core/paths.h"
#include "core/thread_pool.h"
#include "harness/run_info.h"
#include "offroad/error.h"
#include "scenario/suite.h"
#include "terrain/generator.h"

namespace offroad {

namespace fs = std::filesystem;

EvalResult run_evaluation(const EvalConfig& config, const ControllerRegistry& registry) {
  // validate everything up front: nothing runs and no file is touched on bad input
  if (config.repeats < 1) throw InputError("--repeats must be >= 1 (got " + std::to_string(config.repeats) + ")");
  if (config.jobs < 1) throw InputError("--jobs must be >= 1 (got " + std::to_string(config.jobs) + ")");
  if (config.routes == 0 || config.routes < -1)
    throw InputError("--routes must be >= 1 (got " + std::to_string(config.routes) + ")");
  registry.create(config.controller, config.controller_config);  // throws on unknown name / bad config
  const Suite suite = load_suite(config.suite);
  const int n_routes = config.routes < 0 ? static_cast<int>(suite.routes.size()) : config.routes;
  if (n_routes > static_cast<int>(suite.routes.size()))
    throw InputError("--routes " + std::to_string(n_routes) + ": suite \"" + suite.name + "\" has only " +
                     std::to_string(suite.routes.size()) + " routes");

  ThreadPool pool(config.jobs);
  std::vector<std::shared_ptr<const Terrain>> terrains(n_routes);
  pool.parallel_for(n_routes, [&](size_t i, int) {
    terrains[i] = std::make_shared<const Terrain>(generate_terrain(suite.routes[i].terrain));
  });
  // a vehicle model that does not compile is bad input, reported before anything runs
  { World probe(suite.routes[0], terrains[0], config.episode.world); }

  std::ofstream episodes_file;
  if (!config.out_dir.empty()) {
    fs::create_directories(config.out_dir);
    episodes_file.open(config.out_dir / "episodes.jsonl", std::ios::trunc);
    if (!episodes_file) throw InputError((config.out_dir / "episodes.jsonl").string() + ": cannot write");
  }

  struct Job {
    int route_index;
    uint64_t seed;
  };
  std::vector<Job> jobs;
  for (int r = 0; r < n_routes; ++r)
    for (int k = 0; k < config.repeats; ++k) jobs.push_back({r, config.seed + static_cast<uint64_t>(k)});

  std::vector<EpisodeRecord> records(jobs.size());
  std::mutex mutex;
  size_t finished = 0;
  const auto start = std::chrono::steady_clock::now();
  pool.parallel_for(jobs.size(), [&](size_t j, int) {
    const Job& job = jobs[j];
    const Route& route = suite.routes[job.route_index];
    EpisodeRecord record;
    // the world itself failed (e.g. a model that does not compile): record it, keep the run going
    auto world_failed = [&](const std::string& detail) {
      record = EpisodeRecord{};
      record.route = route.id;
      record.category = route.category;
      record.controller = config.controller;
      record.seed = job.seed;
      record.route_length_m = route.length();
      record.outcome = Outcome::sim_unstable;
      record.detail = detail;
    };
    try {
      auto controller = registry.create(config.controller, config.controller_config);
      record = run_episode(route, terrains[job.route_index], *controller, job.seed, config.episode);
    } catch (const std::exception& e) {
      world_failed(e.what());
    } catch (...) {
      world_failed("unknown exception (not derived from std::exception)");
    }
    record.suite = suite.name;
    record.route_index = job.route_index;
    std::lock_guard lock(mutex);
    if (episodes_file.is_open()) {
      episodes_file << to_json(record).dump() << '\n';
      episodes_file.flush();
    }
    ++finished;
    if (config.progress) {
      const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const double eta = elapsed / finished * (jobs.size() - finished);
      std::fprintf(stderr, "[%zu/%zu] %s %s seed %llu: %s (completion %.2f, %.1f m/s)  eta %.0fs\n", finished,
                   jobs.size(), config.controller.c_str(), route.id.c_str(),
                   static_cast<unsigned long long>(job.seed), outcome_name(record.outcome), record.completion,
                   record.mean_speed, eta);
    }
    if (config.on_episode) config.on_episode(record);
    records[j] = std::move(record);
  });

  EvalResult result;
  result.records = std::move(records);
  std::sort(result.records.begin(), result.records.end(), [](const EpisodeRecord& a, const EpisodeRecord& b) {
    return std::tie(a.route_index, a.seed) < std::tie(b.route_index, b.seed);
  });
  result.metrics = compute_metrics(result.records);
  result.summary = {{"controller", config.controller},
                    {"controller_config", registry.create(config.controller, config.controller_config)->parameters().values()},
                    {"suite", suite.name},
                    {"category", suite.category},
                    {"routes", n_routes},
                    {"repeats", config.repeats},
                    {"seed", config.seed},
                    {"jobs", config.jobs},
                    {"metrics", to_json(result.metrics)},
                    {"run", run_info()}};
  if (!config.out_dir.empty()) write_file_atomic(config.out_dir / "summary.json", result.summary.dump(2) + "\n");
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
  os << std::left << std::setw(static_cast<int>(name_width)) << "row" << "  " << std::setw(20) << "success_rate"
     << "  " << std::setw(20) << "completion" << "  " << std::setw(22) << "mean_speed (m/s)" << "  "
     << "time_per_decision_ms" << "  episodes\n";
  for (const auto& [name, m] : rows) {
    os << std::left << std::setw(static_cast<int>(name_width)) << name << "  " << std::setw(20)
       << cell(m.success_rate, 2) << "  " << std::setw(20) << cell(m.completion, 2) << "  " << std::setw(22)
       << cell(m.mean_speed, 2) << "  " << std::setw(20) << cell(m.time_per_decision_ms, 3) << "  " << m.episodes
       << "\n";
  }
  return os.str();
}

}  // namespace offroad
