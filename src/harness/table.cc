#include "harness/table.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <map>

#include "core/json_reader.h"
#include "core/paths.h"
#include "core/run_folder.h"
#include "harness/evaluation.h"
#include "harness/figures.h"
#include "harness/mpi_shard.h"
#include "harness/plugins.h"
#include "harness/run_info.h"
#include "harness/run_store.h"
#include "harness/table_report.h"
#include "offroad/error.h"
#include "scenario/suite.h"

namespace offroad {

namespace {
// a suite given as a path ("my/suite.json", "/tmp/s.json") is named by its file's stem, as its route map
std::filesystem::path row_run_dir(const std::filesystem::path& table_dir, const std::string& row,
                                  const TableRowRun& run, const std::string& suite_name_or_file) {
  const std::string suite = std::filesystem::path(suite_name_or_file).stem().string();
  return run.folder.empty() ? table_dir / "runs" / row / suite : table_dir / "runs" / row / run.folder / suite;
}

// routes_<suite>.png for each suite of at most 40 routes (records[suite][row]) and learning_curves.png into out_dir;
// returns ", <file>" for each file written. curve_keys[row]: the baselines/ folder a learned row
// evaluates (its controller for the others); a folder's learning curves take the colour of the row
// named like it (tadpo, dagger-res), else of the first row that reads it (the teacher's folder is
// also RL+MPPI's prior). The table's own files are already written, so a figure that cannot be
// drawn is a warning, never the table's failure.
std::string write_table_figures(const std::filesystem::path& out_dir, const std::filesystem::path& baselines,
                                const std::vector<std::string>& suites,
                                int routes, const std::vector<std::string>& labels,
                                const std::vector<std::string>& row_names,
                                const std::vector<std::string>& curve_keys,
                                const std::vector<std::vector<std::vector<EpisodeRecord>>>& records) {
  std::string written;
  // draw() returns false when there is nothing to draw
  auto attempt = [&](const std::filesystem::path& file, const std::function<bool()>& draw) {
    try {
      if (draw()) written += ", " + file.string();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "warning: %s not written: %s\n", file.string().c_str(), e.what());
    }
  };
  for (size_t k = 0; k < suites.size(); ++k) {
    if (table_suite_view(suites[k]) == "large") continue;  // 100 routes: too many panels to read
    // a suite given as a path ("my/suite.json") is named by its file's stem
    const auto file = out_dir / ("routes_" + std::filesystem::path(suites[k]).stem().string() + ".png");
    attempt(file, [&] {
      Suite suite = load_suite(suites[k]);
      if (routes >= 0 && suite.routes.size() > static_cast<size_t>(routes)) suite.routes.resize(routes);
      // a panel per route: past a few dozen the picture is unreadable (and tens of megabytes)
      constexpr size_t kMostRouteMapPanels = 40;
      if (suite.routes.size() > kMostRouteMapPanels) return false;
      write_route_maps(suite, labels, records[k], file);
      return true;
    });
  }
  const auto file = out_dir / "learning_curves.png";
  attempt(file, [&] {
    if (read_learning_curves(baselines).empty()) return false;  // no learned method (not an error)
    std::map<std::string, size_t> colour_of;
    for (size_t i = 0; i < curve_keys.size(); ++i)
      if (row_names[i] == curve_keys[i]) colour_of.emplace(curve_keys[i], i);
    for (size_t i = 0; i < curve_keys.size(); ++i) colour_of.emplace(curve_keys[i], i);
    write_learning_curves(baselines, file, colour_of);
    return true;
  });
  return written;
}

// on_suite[row][k]: whether the row is evaluated on config.suites[k] (a large-view suite only for
// the rows of config.large_rows)
std::vector<std::vector<char>> rows_on_suites(const TableConfig& config, const std::vector<TableRow>& all_rows,
                                              const std::vector<TableRow>& rows) {
  std::vector<std::string> large;
  if (!config.large_rows.empty())
    for (const TableRow& r : select_rows(all_rows, config.large_rows)) large.push_back(r.name);
  std::vector<std::vector<char>> on(rows.size(), std::vector<char>(config.suites.size(), 1));
  for (size_t i = 0; i < rows.size(); ++i)
    for (size_t k = 0; k < config.suites.size(); ++k)
      if (!config.large_rows.empty() && table_suite_view(config.suites[k]) == "large")
        on[i][k] = std::find(large.begin(), large.end(), rows[i].name) != large.end();
  return on;
}
}  // namespace

std::vector<TableRow> table_rows(const TableConfig& config) { return select_rows(all_table_rows(config.rows_file), config.rows); }

std::filesystem::path table_baselines(const TableConfig& config) {
  return config.baselines_dir.empty() ? data_path("baselines") : config.baselines_dir;
}

TableResult run_generated_table(const GeneratedTableOptions& options, const nlohmann::json& rows,
                                const std::vector<std::string>& extra_rows, const std::vector<std::string>& suites,
                                const std::filesystem::path& out_dir, const std::string& name,
                                const ControllerRegistry& registry) {
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) throw InputError(out_dir.string() + ": cannot create the folder: " + ec.message());
  TableConfig table;
  table.rows_file = out_dir / (name + "_rows.json");
  write_file_atomic(table.rows_file, rows.dump(2) + "\n");
  std::string selector;
  for (const auto& r : rows.at("rows")) selector += (selector.empty() ? "" : ",") + r.at("name").get<std::string>();
  for (const auto& r : extra_rows) selector += (selector.empty() ? "" : ",") + r;
  table.rows = selector;
  table.suites = suites;
  table.large_rows = "";
  table.routes = options.routes;
  table.jobs = options.jobs;
  table.decision_time_limit_s = options.decision_time_limit_s;
  table.out_dir = out_dir;
  table.name = name + "_table";
  table.resume = options.resume;
  table.overwrite = options.overwrite;
  table.stop = options.stop;
  return run_table(table, registry);
}

TableResult run_table(const TableConfig& config, const ControllerRegistry& registry) {
  if (config.repeats < 1) throw InputError("--repeats must be >= 1");
  if (config.jobs < 1) throw InputError("--jobs must be >= 1");
  if (config.routes == 0 || config.routes < -1) throw InputError("--routes must be >= 1 (got " + std::to_string(config.routes) + ")");
  if (config.shard.count < 1 || config.shard.index < 0 || config.shard.index >= config.shard.count)
    throw InputError("--shard " + config.shard.name() + ": expected i/N with 0 <= i < N");
  const std::vector<TableRow> all_rows = all_table_rows(config.rows_file);
  const std::vector<TableRow> rows = select_rows(all_rows, config.rows);
  const std::vector<std::vector<char>> on_suite = rows_on_suites(config, all_rows, rows);
  const std::filesystem::path baselines = table_baselines(config);
  std::vector<std::vector<TableRowRun>> row_runs;
  for (const auto& row : rows) row_runs.push_back(table_row_runs(row, baselines));
  const nlohmann::json paper_tables = JsonDocument::load(data_path("baselines/paper_tables.json")).json();
  const std::string name = config.name.empty() ? default_table_name(all_rows, config.rows) : config.name;
  // each suite's episode count, so every (row, suite) run knows where its episodes sit in the
  // table's episode list: shards then balance across the whole table, not within each run
  std::vector<size_t> suite_episodes;
  for (const auto& suite : config.suites) {
    const Suite s = load_suite(suite);
    const size_t routes = config.routes < 0 ? s.routes.size() : std::min<size_t>(config.routes, s.routes.size());
    suite_episodes.push_back(routes * static_cast<size_t>(config.repeats));
  }

  nlohmann::json identity_rows = nlohmann::json::array();
  for (const auto& row : rows) identity_rows.push_back(table_row_identity(row));
  nlohmann::json identity = {{"kind", "table"}, {"name", name},       {"rows", identity_rows},
                             {"suites", config.suites}, {"routes", config.routes}, {"repeats", config.repeats},
                             {"seed", config.seed}, {"baselines", baselines.string()}};
  if (!config.large_rows.empty()) identity["large_rows"] = config.large_rows;
  if (!config.shard.whole()) identity["shard"] = {{"index", config.shard.index}, {"count", config.shard.count}};
  const ProcessGroup group = process_group();
  const RunStore store(table_run_kind(), config.out_dir);
  if (config.resume && config.overwrite) throw InputError("--resume and --overwrite: give one (continue the table, or replace it)");
  if (config.resume) {
    const nlohmann::json recorded = store.resumed_identity();
    const nlohmann::json plugins = RunStore::recorded_plugins(recorded);
    for (const auto& row : rows)
      require_recorded_controller(row.controller, registry, plugins, store.identity_file().string());
    store.check_resumes(recorded, identity);
  } else if (group.rank == 0) {
    if (!config.overwrite) refuse_to_replace_run(config.out_dir, /*resumable=*/true);
    store.start(identity);
  }

  TableResult result;
  result.secondary_rank = group.rank != 0;
  size_t table_episodes = 0;
  for (size_t i = 0; i < rows.size(); ++i)
    for (size_t k = 0; k < suite_episodes.size(); ++k) table_episodes += on_suite[i][k] ? suite_episodes[k] * row_runs[i].size() : 0;
  const Shard shard = group.size > 1 ? Shard{} : config.shard;  // under MPI, rank 0 counts the whole table
  result.episodes_expected = static_cast<int>(
      table_episodes > static_cast<size_t>(shard.index) ? (table_episodes - 1 - shard.index) / shard.count + 1 : 0);
  nlohmann::json json_rows = nlohmann::json::array();
  // [suite][row], for the route maps
  std::vector<std::vector<std::vector<EpisodeRecord>>> records(config.suites.size(),
                                                               std::vector<std::vector<EpisodeRecord>>(rows.size()));
  const auto start = std::chrono::steady_clock::now();
  size_t done = 0, offset = 0;
  for (size_t row_index = 0; row_index < rows.size(); ++row_index) {
    const TableRow& row = rows[row_index];
    const std::vector<TableRowRun>& runs = row_runs[row_index];
    nlohmann::json jr = {{"name", row.name}, {"label", row.label}, {"controller", row.controller},
                         {"config", row.config}, {"paper", paper_numbers(paper_tables, row.paper)}};
    if (!row.method.empty()) jr["method"] = row.method, jr["seeds"] = row.seeds, jr["folder"] = table_row_folder(row);
    jr["suites"] = nlohmann::json::array();
    for (size_t k = 0; k < config.suites.size(); ++k)
      if (on_suite[row_index][k]) jr["suites"].push_back(config.suites[k]);
    // keyed by suite name (the paper view's are its categories)
    nlohmann::json categories = nlohmann::json::object();
    std::string error;
    // the table's episode list: rows x runs (seeds) x suites x routes x repeats
    const size_t row_offset = offset;
    for (size_t v = 0; v < runs.size(); ++v)
      for (size_t k = 0; k < config.suites.size(); ++k) offset += on_suite[row_index][k] ? suite_episodes[k] : 0;
    size_t run_offset = row_offset;
    std::vector<std::vector<std::vector<EpisodeRecord>>> got(config.suites.size(),
                                                             std::vector<std::vector<EpisodeRecord>>(runs.size()));
    std::vector<std::string> category(config.suites.size());
    std::vector<std::vector<char>> finished(config.suites.size(), std::vector<char>(runs.size(), 0));
    for (size_t v = 0; v < runs.size() && error.empty() && !result.partial; ++v) {
      for (size_t k = 0; k < config.suites.size() && !result.partial; ++k) {
        if (!on_suite[row_index][k]) continue;
        const std::string& suite = config.suites[k];
        const std::string which = runs[v].seed ? "seed " + std::to_string(*runs[v].seed) + ": " : "";
        try {
          EvalConfig eval;
          eval.controller = row.controller;
          eval.controller_config = runs[v].config;
          eval.suite = suite;
          eval.routes = config.routes;
          eval.repeats = config.repeats;
          eval.seed = config.seed;
          eval.jobs = config.jobs;
          eval.episode.decision_time_limit_s = config.decision_time_limit_s;
          eval.out_dir = row_run_dir(config.out_dir, row.name, runs[v], suite);
          std::error_code ec;
          eval.resume = config.resume && std::filesystem::exists(eval.out_dir / "run.json", ec);
          // a new table replaces the row runs it evaluates (the folder's table was already refused
          // or --overwrite given); rows it does not evaluate are left as they are
          eval.overwrite = !eval.resume;
          eval.shard = config.shard;
          eval.first_episode_index = run_offset;
          eval.stop = config.stop;
          eval.progress = false;
          EvalResult r = run_evaluation(eval, registry);
          result.episodes_done += static_cast<int>(r.records.size());
          result.partial = r.partial;
          if (const std::string reason = unusable_row_reason(r.records); !reason.empty() && !r.partial) {
            error = which + reason;
            break;
          }
          category[k] = r.summary["category"].get<std::string>();
          got[k][v] = std::move(r.records);
          finished[k][v] = 1;
        } catch (const std::exception& e) {
          error = which + e.what();
          break;
        }
        run_offset += suite_episodes[k];
      }
    }
    if (result.partial) break;
    // a suite's cell needs every run of it (a failed row keeps the suites its runs all finished)
    for (size_t k = 0; k < config.suites.size(); ++k) {
      if (category[k].empty()) continue;
      if (std::find(finished[k].begin(), finished[k].end(), 0) != finished[k].end()) continue;
      categories[config.suites[k]] = table_cell_json(runs, got[k]);
      for (const auto& run_records : got[k])
        records[k][row_index].insert(records[k][row_index].end(), run_records.begin(), run_records.end());
    }
    if (result.partial) break;
    ++done;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (group.rank == 0)
      std::fprintf(stderr, "[table %zu/%zu rows, %d/%d episodes] %s %s  (elapsed %.0fs, eta %.0fs)\n", done, rows.size(),
                   result.episodes_done, result.episodes_expected, row.name.c_str(),
                   error.empty() ? "done" : ("FAILED: " + error).c_str(), elapsed,
                   result.episodes_done > 0
                       ? elapsed / result.episodes_done * std::max(0, result.episodes_expected - result.episodes_done)
                       : elapsed / done * (rows.size() - done));
    jr["categories"] = categories;
    if (!error.empty()) {
      jr["error"] = error;
      ++result.failed_rows;
    }
    json_rows.push_back(jr);
  }
  if (result.partial) return result;
  result.json = {{"run", run_info()},
                 {"repeats", config.repeats},
                 {"routes_per_suite", config.routes},
                 {"seed", config.seed},
                 {"suites", config.suites},
                 {"baselines", baselines.string()},
                 {"rows", json_rows}};
  if (!config.shard.whole()) result.json["shard"] = config.shard.name();
  const auto base = config.out_dir / name;
  if (group.rank == 0) result.markdown = write_table_files(result.json, base);
  result.files_written = base.string() + ".{md,json,csv}";
  // a shard's records are a slice of every route's; its merge draws the whole table
  if (group.rank == 0 && (group.size > 1 || config.shard.whole())) {
    std::vector<std::string> labels, names, curve_keys;
    for (const auto& row : rows) {
      labels.push_back(row.label), names.push_back(row.name);
      curve_keys.push_back(row.method.empty() ? row.controller : table_row_folder(row));
    }
    result.files_written +=
        write_table_figures(config.out_dir, baselines, config.suites, config.routes, labels, names, curve_keys, records);
  }
  return result;
}

TableResult merge_tables(const std::filesystem::path& out, const std::vector<std::filesystem::path>& shard_dirs) {
  const nlohmann::json identity = shards_identity(table_run_kind(), shard_dirs);
  const JsonField fields(identity, (shard_dirs[0] / table_run_kind().file).string(), "");
  const std::string name = fields["name"].string();
  // the shards' own tables hold the rows' labels, paper numbers and errors
  std::vector<nlohmann::json> shard_tables;
  for (const auto& dir : shard_dirs) {
    const auto file = dir / (name + ".json");
    std::error_code ec;
    if (!std::filesystem::exists(file, ec))
      throw InputError(file.string() + ": missing, so this shard did not finish; resume it with --resume first");
    shard_tables.push_back(JsonDocument::load(file).json());
  }
  const JsonField first_table(shard_tables[0], (shard_dirs[0] / (name + ".json")).string(), "");
  const JsonField table_rows = first_table["rows"];
  const JsonField suites = fields["suites"];
  TableResult result;
  nlohmann::json json_rows = nlohmann::json::array();
  std::vector<std::vector<std::vector<EpisodeRecord>>> records(suites.size(),
                                                               std::vector<std::vector<EpisodeRecord>>(table_rows.size()));
  std::vector<std::string> labels, names, curve_keys;
  for (size_t i = 0; i < table_rows.size(); ++i) {
    labels.push_back(table_rows.at(i).string_or("label", table_rows.at(i)["name"].string()));
    names.push_back(table_rows.at(i)["name"].string());
    curve_keys.push_back(table_rows.at(i).string_or("folder", table_rows.at(i)["controller"].string()));
    nlohmann::json jr = table_rows.at(i).raw();
    const std::string row = table_rows.at(i)["name"].string();
    jr.erase("error");
    jr["categories"] = nlohmann::json::object();
    for (const auto& table : shard_tables)
      if (i < table["rows"].size() && table["rows"][i].contains("error")) jr["error"] = table["rows"][i]["error"];
    if (jr.contains("error")) ++result.failed_rows;
    // the row's runs, as run_table named their folders (config is not needed to read them)
    std::vector<TableRowRun> row_runs;
    if (auto seeds = table_rows.at(i).find("seeds")) {
      for (size_t v = 0; v < seeds->size(); ++v) {
        const uint64_t seed = seeds->at(v).unsigned_integer();
        row_runs.push_back({"seed" + std::to_string(seed), nullptr, seed});
      }
    } else {
      row_runs.push_back({"", nullptr, std::nullopt});
    }
    // the suites the row ran (all of the table's in a table from before the large view)
    std::vector<std::string> row_suites;
    if (auto listed = table_rows.at(i).find("suites"))
      for (size_t k = 0; k < listed->size(); ++k) row_suites.push_back(listed->at(k).string());
    for (size_t k = 0; k < suites.size(); ++k) {
      const std::string suite = suites.at(k).string();
      if (table_rows.at(i).find("suites") &&
          std::find(row_suites.begin(), row_suites.end(), suite) == row_suites.end())
        continue;
      std::vector<std::vector<EpisodeRecord>> per_run;
      bool usable = true, finished = true;
      for (const TableRowRun& run : row_runs) {
        std::vector<std::filesystem::path> runs;
        for (const auto& dir : shard_dirs) {
          runs.push_back(row_run_dir(dir, row, run, suite));
          std::error_code ec;
          finished = finished && std::filesystem::exists(runs.back() / "summary.json", ec);
        }
        // a failed row has the runs of the suites before its failure, as in a single run
        if (jr.contains("error") && !finished) break;
        EvalResult r = merge_evaluations(row_run_dir(out, row, run, suite), runs);
        result.episodes_done += static_cast<int>(r.records.size());
        if (const std::string reason = unusable_row_reason(r.records); !reason.empty()) {
          if (!jr.contains("error")) {
            jr["error"] = (run.seed ? "seed " + std::to_string(*run.seed) + ": " : std::string()) + reason;
            ++result.failed_rows;
          }
          usable = false;
          break;
        }
        per_run.push_back(std::move(r.records));
      }
      if (!usable) break;
      if (per_run.size() != row_runs.size()) continue;
      jr["categories"][suite] = table_cell_json(row_runs, per_run);
      for (const auto& run_records : per_run) records[k][i].insert(records[k][i].end(), run_records.begin(), run_records.end());
    }
    json_rows.push_back(jr);
  }
  result.episodes_expected = result.episodes_done;
  const std::filesystem::path baselines = fields.string_or("baselines", data_path("baselines").string());
  result.json = {{"run", run_info()},
                 {"repeats", fields["repeats"].integer(1)},
                 {"routes_per_suite", fields["routes"].integer(-1)},
                 {"seed", fields["seed"].unsigned_integer()},
                 {"suites", identity["suites"]},
                 {"baselines", baselines.string()},
                 {"rows", json_rows}};
  RunStore(table_run_kind(), out).start(identity);
  const auto base = out / name;
  result.markdown = write_table_files(result.json, base);
  result.files_written = base.string() + ".{md,json,csv}";
  result.files_written += write_table_figures(out, baselines, identity["suites"].get<std::vector<std::string>>(),
                                              static_cast<int>(fields["routes"].integer(-1)), labels, names,
                                              curve_keys, records);
  return result;
}

}  // namespace offroad
