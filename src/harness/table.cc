#include "harness/table.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <iomanip>
#include <map>
#include <sstream>

#include "core/json_reader.h"
#include "core/paths.h"
#include "harness/evaluation.h"
#include "harness/figures.h"
#include "harness/mpi_shard.h"
#include "harness/run_info.h"
#include "offroad/error.h"
#include "scenario/suite.h"

namespace offroad {

namespace {
std::string fixed(double v, int precision) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(precision) << v;
  return os.str();
}

/// The paper's numbers for a row, or null.
nlohmann::json paper_numbers(const nlohmann::json& paper_tables, const nlohmann::json& ref) {
  if (ref.is_null()) return nullptr;
  const auto table = ref.value("table", "");
  if (!paper_tables.contains(table)) return nullptr;
  for (const auto& row : paper_tables[table])
    if (row.value("planner", "") == ref.value("planner", "") && row.value("controller", "") == ref.value("controller", ""))
      return row;
  return nullptr;
}
}  // namespace

std::vector<TableRow> load_table_rows() { return load_table_rows(data_path("baselines/rows.json")); }

std::vector<TableRow> load_table_rows(const std::filesystem::path& file) {
  const JsonDocument doc = JsonDocument::load(file);
  const JsonField rows = doc.root()["rows"];
  std::vector<TableRow> out;
  for (size_t i = 0; i < rows.size(); ++i) {
    const JsonField r = rows.at(i);
    r.expect_only({"name", "label", "controller", "config", "sets", "paper"});
    TableRow row;
    row.name = r["name"].string();
    row.label = r.string_or("label", row.name);
    row.controller = r["controller"].string();
    if (auto c = r.find("config")) {
      if (!c->is_object()) c->fail("expected an object");
      row.config = c->raw();
    }
    if (auto s = r.find("sets"))
      for (size_t k = 0; k < s->size(); ++k) row.sets.push_back(s->at(k).string());
    if (auto p = r.find("paper")) row.paper = p->raw();
    for (const auto& existing : out)
      if (existing.name == row.name) r["name"].fail("duplicate row \"" + row.name + "\"");
    out.push_back(std::move(row));
  }
  return out;
}

std::vector<TableRow> select_rows(const std::vector<TableRow>& rows, const std::string& selector) {
  if (selector.empty() || selector == "all") return rows;
  std::vector<TableRow> out;
  for (const auto& r : rows)
    for (const auto& s : r.sets)
      if (s == selector) out.push_back(r);
  if (!out.empty()) return out;
  std::stringstream ss(selector);
  std::string name;
  while (std::getline(ss, name, ',')) {
    bool found = false;
    for (const auto& r : rows)
      if (r.name == name) {
        out.push_back(r);
        found = true;
      }
    if (!found) {
      std::string known;
      for (const auto& r : rows) known += (known.empty() ? "" : ", ") + r.name;
      throw InputError("--rows: unknown row or row set \"" + name + "\" (rows: " + known + ")");
    }
  }
  return out;
}

namespace {
// The table's markdown and csv from its json; writes <base>.{md,json,csv} and returns the markdown.
// A row whose every episode ended as controller_error did not run at all (a missing checkpoint, a
// controller that throws on every call): its zeros would read as measured results, so the table
// reports it as failed instead, with the first episode's message.
std::string unusable_row_reason(const std::vector<EpisodeRecord>& records) {
  if (records.empty()) return {};
  for (const EpisodeRecord& r : records)
    if (r.outcome != Outcome::controller_error) return {};
  return "every episode ended as controller_error (" + records.front().route + ": " + records.front().detail + ")";
}

std::string write_table_files(const nlohmann::json& table, const std::filesystem::path& base) {
  const int repeats = table["repeats"].get<int>();
  const std::vector<std::string> suites = table["suites"].get<std::vector<std::string>>();
  std::ostringstream md, csv;
  const auto& run = table["run"];
  md << "# offroad-bench comparison table\n\n"
     << "- revision `" << run["git_revision"].get<std::string>() << "`, " << run["date"].get<std::string>() << "\n"
     << "- machine: " << run["machine"].get<std::string>() << "\n"
     << "- command: `" << run["command"].get<std::string>() << "`\n"
     << "- " << repeats << " episode(s) per route; intervals are 95% (Wilson for sr, Student-t otherwise); "
     << "paper numbers (BeamNG) in parentheses: compare shapes, not values.\n\n";
  md << "| row |";
  for (const auto& s : suites) md << " " << s << " sr | cp | ms |";
  md << " ti (ms) |\n|---|";
  for (size_t i = 0; i < suites.size(); ++i) md << "---|---|---|";
  md << "---|\n";
  csv << "row,controller,category,episodes,sr,sr_low,sr_high,cp,cp_low,cp_high,ms,ms_low,ms_high,ti_ms,paper_sr,paper_cp,"
         "paper_ms,error\n";
  for (const auto& jr : table["rows"]) {
    md << "| " << jr["label"].get<std::string>() << " |";
    double ti_sum = 0;
    int ti_n = 0;
    for (const auto& s : suites) {
      const auto& paper = jr["paper"];
      const bool has_paper = paper.is_object() && paper.contains(s);
      auto paper_cell = [&](const char* key, int precision) {
        return has_paper ? " (" + fixed(paper[s][key].get<double>(), precision) + ")" : std::string();
      };
      if (!jr["categories"].contains(s)) {
        md << " - | - | - |";
        csv << jr["name"].get<std::string>() << "," << jr["controller"].get<std::string>() << "," << s
            << ",0,,,,,,,,,,,,,,\"" << jr.value("error", std::string()) << "\"\n";
        continue;
      }
      const auto& m = jr["categories"][s];
      auto est = [&](const char* key, int precision) {
        const auto& e = m[key];
        return fixed(e["mean"].get<double>(), precision) + " [" + fixed(e["low"].get<double>(), precision) + ", " +
               fixed(e["high"].get<double>(), precision) + "]";
      };
      md << " " << est("success_rate", 2) << paper_cell("sr", 2) << " | " << est("completion", 2)
         << paper_cell("cp", 2) << " | " << est("mean_speed", 1) << paper_cell("ms", 2) << " |";
      ti_sum += m["time_per_decision_ms"]["mean"].get<double>();
      ++ti_n;
      csv << jr["name"].get<std::string>() << "," << jr["controller"].get<std::string>() << "," << s << ","
          << m["episodes"].get<int>();
      for (const char* key : {"success_rate", "completion", "mean_speed"})
        csv << "," << m[key]["mean"].get<double>() << "," << m[key]["low"].get<double>() << ","
            << m[key]["high"].get<double>();
      csv << "," << m["time_per_decision_ms"]["mean"].get<double>();
      for (const char* key : {"sr", "cp", "ms"}) csv << "," << (has_paper ? fixed(paper[s][key].get<double>(), 2) : "");
      csv << ",\n";
    }
    md << " " << (ti_n ? fixed(ti_sum / ti_n, 3) : "-") << " |\n";
    if (jr.contains("error")) md << "| ↳ **" << jr["name"].get<std::string>() << " failed**: " << jr["error"].get<std::string>() << " |\n";
  }
  write_file_atomic(base.string() + ".md", md.str());
  write_file_atomic(base.string() + ".json", table.dump(2) + "\n");
  write_file_atomic(base.string() + ".csv", csv.str());
  return md.str();
}

std::filesystem::path row_run_dir(const std::filesystem::path& table_dir, const std::string& row, const std::string& suite) {
  return table_dir / "runs" / row / suite;
}

// routes_<suite>.png for each suite (records[suite][row]) and learning_curves.png into out_dir;
// returns ", <file>" for each file written. A learned method (baselines/<controller>/) is drawn in
// the colour of the first row that runs it. The table's own files are already written, so a figure
// that cannot be drawn is a warning, never the table's failure.
std::string write_table_figures(const std::filesystem::path& out_dir, const std::vector<std::string>& suites,
                                int routes, const std::vector<std::string>& labels,
                                const std::vector<std::string>& controllers,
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
    // a suite given as a path ("my/suite.json") is named by its file's stem
    const auto file = out_dir / ("routes_" + std::filesystem::path(suites[k]).stem().string() + ".png");
    attempt(file, [&] {
      Suite suite = load_suite(suites[k]);
      if (routes >= 0 && suite.routes.size() > static_cast<size_t>(routes)) suite.routes.resize(routes);
      write_route_maps(suite, labels, records[k], file);
      return true;
    });
  }
  const auto file = out_dir / "learning_curves.png";
  attempt(file, [&] {
    const auto baselines = data_path("baselines");
    if (read_learning_curves(baselines).empty()) return false;  // no learned method (not an error)
    std::map<std::string, size_t> colour_of;
    for (size_t i = 0; i < controllers.size(); ++i) colour_of.emplace(controllers[i], i);
    write_learning_curves(baselines, file, colour_of);
    return true;
  });
  return written;
}
}  // namespace

TableResult run_table(const TableConfig& config, const ControllerRegistry& registry) {
  if (config.repeats < 1) throw InputError("--repeats must be >= 1");
  if (config.jobs < 1) throw InputError("--jobs must be >= 1");
  if (config.routes == 0 || config.routes < -1) throw InputError("--routes must be >= 1 (got " + std::to_string(config.routes) + ")");
  if (config.shard.count < 1 || config.shard.index < 0 || config.shard.index >= config.shard.count)
    throw InputError("--shard " + config.shard.name() + ": expected i/N with 0 <= i < N");
  std::vector<TableRow> all_rows = load_table_rows();
  if (!config.rows_file.empty()) {
    for (auto& extra : load_table_rows(config.rows_file)) {
      for (const auto& r : all_rows)
        if (r.name == extra.name)
          throw InputError(config.rows_file.string() + ": row \"" + extra.name +
                           "\" is already a row of baselines/rows.json; choose another name");
      all_rows.push_back(std::move(extra));
    }
  }
  const std::vector<TableRow> rows = select_rows(all_rows, config.rows);
  const nlohmann::json paper_tables = JsonDocument::load(data_path("baselines/paper_tables.json")).json();
  std::string name = config.name;
  if (name.empty()) {
    bool is_set = false;
    for (const auto& r : all_rows)
      for (const auto& s : r.sets) is_set = is_set || s == config.rows;
    name = config.rows.empty() || config.rows == "all" ? "table" : is_set ? config.rows : "table_custom";
    for (auto& c : name)
      if (c == '-') c = '_';
  }
  // each suite's episode count, so every (row, suite) run knows where its episodes sit in the
  // table's episode list: shards then balance across the whole table, not within each run
  std::vector<size_t> suite_episodes;
  for (const auto& suite : config.suites) {
    const Suite s = load_suite(suite);
    const size_t routes = config.routes < 0 ? s.routes.size() : std::min<size_t>(config.routes, s.routes.size());
    suite_episodes.push_back(routes * static_cast<size_t>(config.repeats));
  }

  nlohmann::json identity_rows = nlohmann::json::array();
  for (const auto& row : rows) identity_rows.push_back({{"name", row.name}, {"controller", row.controller}, {"config", row.config}});
  nlohmann::json identity = {{"kind", "table"}, {"name", name},       {"rows", identity_rows},
                             {"suites", config.suites}, {"routes", config.routes}, {"repeats", config.repeats},
                             {"seed", config.seed}};
  if (!config.shard.whole()) identity["shard"] = {{"index", config.shard.index}, {"count", config.shard.count}};
  const ProcessGroup group = process_group();
  const std::filesystem::path run_file = config.out_dir / "table_run.json";
  if (config.resume) {
    std::error_code ec;
    if (!std::filesystem::exists(run_file, ec))
      throw InputError("--resume " + config.out_dir.string() + ": no table_run.json there, so nothing to resume");
    check_same_run(JsonDocument::load(run_file).json(), identity, run_file.string());
  } else if (group.rank == 0) {
    nlohmann::json recorded = identity;
    recorded["run"] = run_info();
    write_file_atomic(run_file, recorded.dump(2) + "\n");
  }

  TableResult result;
  result.secondary_rank = group.rank != 0;
  size_t table_episodes = 0;
  for (size_t n : suite_episodes) table_episodes += n * rows.size();
  const Shard shard = group.size > 1 ? Shard{} : config.shard;  // under MPI, rank 0 counts the whole table
  result.episodes_expected = static_cast<int>(
      table_episodes > static_cast<size_t>(shard.index) ? (table_episodes - 1 - shard.index) / shard.count + 1 : 0);
  nlohmann::json json_rows = nlohmann::json::array();
  // [suite][row], for the route maps
  std::vector<std::vector<std::vector<EpisodeRecord>>> records(config.suites.size(),
                                                               std::vector<std::vector<EpisodeRecord>>(rows.size()));
  const auto start = std::chrono::steady_clock::now();
  size_t done = 0, offset = 0;
  for (const auto& row : rows) {
    const size_t row_index = json_rows.size();
    nlohmann::json jr = {{"name", row.name}, {"label", row.label}, {"controller", row.controller},
                         {"config", row.config}, {"paper", paper_numbers(paper_tables, row.paper)}};
    nlohmann::json categories = nlohmann::json::object();
    std::string error;
    const size_t row_offset = offset;
    for (size_t k = 0; k < config.suites.size(); ++k) offset += suite_episodes[k];
    size_t suite_offset = row_offset;
    for (size_t k = 0; k < config.suites.size() && !result.partial; ++k) {
      const std::string& suite = config.suites[k];
      try {
        EvalConfig eval;
        eval.controller = row.controller;
        eval.controller_config = row.config;
        eval.suite = suite;
        eval.routes = config.routes;
        eval.repeats = config.repeats;
        eval.seed = config.seed;
        eval.jobs = config.jobs;
        eval.episode.decision_time_limit_s = config.decision_time_limit_s;
        eval.out_dir = row_run_dir(config.out_dir, row.name, suite);
        std::error_code ec;
        eval.resume = config.resume && std::filesystem::exists(eval.out_dir / "run.json", ec);
        eval.shard = config.shard;
        eval.first_episode_index = suite_offset;
        eval.stop = config.stop;
        eval.progress = false;
        const EvalResult r = run_evaluation(eval, registry);
        result.episodes_done += static_cast<int>(r.records.size());
        result.partial = r.partial;
        if (const std::string reason = unusable_row_reason(r.records); !reason.empty() && !r.partial) {
          error = reason;
          break;
        }
        categories[r.summary["category"].get<std::string>()] = to_json(r.metrics);
        records[k][row_index] = r.records;
      } catch (const std::exception& e) {
        error = e.what();
        break;
      }
      suite_offset += suite_episodes[k];
    }
    if (result.partial) break;
    ++done;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (group.rank == 0)
      std::fprintf(stderr, "[table %zu/%zu rows] %s %s  (elapsed %.0fs, eta %.0fs)\n", done, rows.size(),
                   row.name.c_str(), error.empty() ? "done" : ("FAILED: " + error).c_str(), elapsed,
                   elapsed / done * (rows.size() - done));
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
                 {"rows", json_rows}};
  if (!config.shard.whole()) result.json["shard"] = config.shard.name();
  const auto base = config.out_dir / name;
  if (group.rank == 0) result.markdown = write_table_files(result.json, base);
  result.files_written = base.string() + ".{md,json,csv}";
  // a shard's records are a slice of every route's; its merge draws the whole table
  if (group.rank == 0 && (group.size > 1 || config.shard.whole())) {
    std::vector<std::string> labels, controllers;
    for (const auto& row : rows) labels.push_back(row.label), controllers.push_back(row.controller);
    result.files_written +=
        write_table_figures(config.out_dir, config.suites, config.routes, labels, controllers, records);
  }
  return result;
}

TableResult merge_tables(const std::filesystem::path& out, const std::vector<std::filesystem::path>& shard_dirs) {
  if (shard_dirs.empty()) throw InputError("merge: give the output folders of the shards to merge");
  nlohmann::json identity;
  for (size_t i = 0; i < shard_dirs.size(); ++i) {
    const auto file = shard_dirs[i] / "table_run.json";
    nlohmann::json other = JsonDocument::load(file).json();
    if (!other.is_object() || other.value("kind", "") != "table")
      throw InputError(file.string() + ": not the table_run.json of an `offroad table` folder");
    other.erase("shard");
    other.erase("run");
    if (i == 0) {
      identity = other;
      continue;
    }
    const std::string field = first_difference(other, identity);
    if (!field.empty())
      throw InputError(file.string() + ": not the same table as " + shard_dirs[0].string() + " (they differ in " +
                       (field == "." ? std::string("everything") : field) + ")");
  }
  const JsonField fields(identity, (shard_dirs[0] / "table_run.json").string(), "");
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
  std::vector<std::string> labels, controllers;
  for (size_t i = 0; i < table_rows.size(); ++i) {
    labels.push_back(table_rows.at(i).string_or("label", table_rows.at(i)["name"].string()));
    controllers.push_back(table_rows.at(i)["controller"].string());
    nlohmann::json jr = table_rows.at(i).raw();
    const std::string row = table_rows.at(i)["name"].string();
    jr.erase("error");
    jr["categories"] = nlohmann::json::object();
    for (const auto& table : shard_tables)
      if (i < table["rows"].size() && table["rows"][i].contains("error")) jr["error"] = table["rows"][i]["error"];
    if (jr.contains("error")) ++result.failed_rows;
    for (size_t k = 0; k < suites.size(); ++k) {
      const std::string suite = suites.at(k).string();
      std::vector<std::filesystem::path> runs;
      bool finished_everywhere = true;
      for (const auto& dir : shard_dirs) {
        runs.push_back(row_run_dir(dir, row, suite));
        std::error_code ec;
        finished_everywhere = finished_everywhere && std::filesystem::exists(runs.back() / "summary.json", ec);
      }
      // a failed row has the runs of the suites before its failure, as in a single run
      if (jr.contains("error") && !finished_everywhere) continue;
      EvalResult r = merge_evaluations(row_run_dir(out, row, suite), runs);
      result.episodes_done += static_cast<int>(r.records.size());
      if (const std::string reason = unusable_row_reason(r.records); !reason.empty()) {
        if (!jr.contains("error")) {
          jr["error"] = reason;
          ++result.failed_rows;
        }
        break;
      }
      jr["categories"][r.summary["category"].get<std::string>()] = to_json(r.metrics);
      records[k][i] = std::move(r.records);
    }
    json_rows.push_back(jr);
  }
  result.episodes_expected = result.episodes_done;
  result.json = {{"run", run_info()},
                 {"repeats", fields["repeats"].integer(1)},
                 {"routes_per_suite", fields["routes"].integer(-1)},
                 {"seed", fields["seed"].unsigned_integer()},
                 {"suites", identity["suites"]},
                 {"rows", json_rows}};
  nlohmann::json recorded = identity;
  recorded["run"] = run_info();
  write_file_atomic(out / "table_run.json", recorded.dump(2) + "\n");
  const auto base = out / name;
  result.markdown = write_table_files(result.json, base);
  result.files_written = base.string() + ".{md,json,csv}";
  result.files_written += write_table_figures(out, identity["suites"].get<std::vector<std::string>>(),
                                              static_cast<int>(fields["routes"].integer(-1)), labels, controllers,
                                              records);
  return result;
}

}  // namespace offroad
