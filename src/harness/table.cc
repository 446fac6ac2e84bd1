#include "harness/table.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <iomanip>
#include <map>
#include <sstream>

#include "core/json_reader.h"
#include "core/paths.h"
#include "core/run_folder.h"
#include "harness/evaluation.h"
#include "harness/figures.h"
#include "harness/mpi_shard.h"
#include "harness/plugins.h"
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
    r.expect_only({"name", "label", "controller", "config", "sets", "paper", "method", "seeds", "checkpoint_key", "folder", "train"});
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
    row.method = r.string_or("method", "");
    row.checkpoint_key = r.string_or("checkpoint_key", "checkpoint");
    row.folder = r.string_or("folder", row.method);
    if (!row.method.empty() && (row.folder.empty() || row.folder.find('/') != std::string::npos || row.folder[0] == '.'))
      r["folder"].fail("expected a folder name under baselines/ (no '/', not starting with '.')");
    if (auto t = r.find("train")) {
      if (row.method.empty()) t->fail("train options without a method");
      t->expect_only({"student_base", "student_sensor", "student_guidance", "teacher_base"});
      row.student_base = t->string_or("student_base", "");
      row.student_sensor = t->string_or("student_sensor", "");
      row.student_guidance = t->string_or("student_guidance", "");
      const std::string guidance = t->string_or("student_guidance", "sparse");
      if (guidance != "sparse" && guidance != "dense") (*t)["student_guidance"].fail("must be \"sparse\" or \"dense\"");
      row.teacher_base = t->string_or("teacher_base", "");
      for (const char* key : {"student_base", "teacher_base"}) {
        const std::string v = t->string_or(key, "none");
        if (v != "none" && v != "pid") (*t)[key].fail("must be \"none\" or \"pid\"");
      }
      const std::string sensor = t->string_or("student_sensor", "depth");
      if (sensor != "depth" && sensor != "height_patch") (*t)["student_sensor"].fail("must be \"depth\" or \"height_patch\"");
    }
    if (auto s = r.find("seeds")) {
      if (row.method.empty()) (*s).fail("seeds without a method: only a learned row has checkpoints per seed");
      if (s->size() == 0) (*s).fail("expected at least one seed");
      for (size_t k = 0; k < s->size(); ++k) {
        const uint64_t seed = s->at(k).unsigned_integer();
        if (std::find(row.seeds.begin(), row.seeds.end(), seed) != row.seeds.end())
          s->at(k).fail("seed " + std::to_string(seed) + " is listed twice");
        row.seeds.push_back(seed);
      }
    } else if (!row.method.empty()) {
      row.seeds = {0};
    }
    if (!row.method.empty() && row.config.contains(row.checkpoint_key))
      r["config"].fail("sets \"" + row.checkpoint_key + "\", which the table sets for the row's method \"" + row.method +
                       "\" (<baselines>/" + row.method + "/seed<S>/policy.ckpt)");
    for (const auto& existing : out)
      if (existing.name == row.name) r["name"].fail("duplicate row \"" + row.name + "\"");
    out.push_back(std::move(row));
  }
  return out;
}

std::filesystem::path table_checkpoint(const std::filesystem::path& baselines, const std::string& folder, uint64_t seed) {
  return baselines / folder / ("seed" + std::to_string(seed)) / "policy.ckpt";
}

std::string table_row_folder(const TableRow& row) { return row.folder.empty() ? row.method : row.folder; }

std::vector<TableRowRun> table_row_runs(const TableRow& row, const std::filesystem::path& baselines) {
  if (row.method.empty()) return {{"", row.config, std::nullopt}};
  std::vector<TableRowRun> runs;
  for (const uint64_t seed : row.seeds) {
    TableRowRun run{"seed" + std::to_string(seed), row.config, seed};
    run.config[row.checkpoint_key] = table_checkpoint(baselines, table_row_folder(row), seed).string();
    runs.push_back(std::move(run));
  }
  return runs;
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

// One (row, suite) cell's json: the metrics of every episode of the row's runs pooled (for a
// learned row, routes x seeds: the 95% intervals are over all of them) and, for a learned row, the
// per-seed means with their mean and sample std across seeds.
nlohmann::json category_json(const std::vector<TableRowRun>& runs, const std::vector<std::vector<EpisodeRecord>>& per_run) {
  std::vector<EpisodeRecord> pooled;
  for (const auto& records : per_run) pooled.insert(pooled.end(), records.begin(), records.end());
  nlohmann::json j = to_json(compute_metrics(pooled));
  if (runs.empty() || !runs.front().seed) return j;
  nlohmann::json seeds = {{"count", runs.size()}, {"seed", nlohmann::json::array()}};
  std::vector<Metrics> each;
  for (size_t v = 0; v < runs.size(); ++v) {
    seeds["seed"].push_back(*runs[v].seed);
    each.push_back(compute_metrics(per_run[v]));
  }
  const auto& specs = metric_specs();
  for (size_t i = 0; i < specs.size(); ++i) {
    std::vector<double> values;
    for (const Metrics& m : each) values.push_back(m.estimates.at(i).mean);
    double mean = 0, var = 0;
    for (double v : values) mean += v / values.size();
    for (double v : values) var += (v - mean) * (v - mean);
    const double sd = values.size() > 1 ? std::sqrt(var / (values.size() - 1)) : 0.0;
    seeds[specs[i].key] = {{"per_seed", values}, {"mean", mean}, {"std", sd}};
  }
  j["seeds"] = seeds;
  return j;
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
     << "a learned row with several seeds shows the mean ± std across seeds, then the interval over all its "
     << "episodes (routes x seeds); paper numbers (BeamNG) in parentheses: compare shapes, not values.\n\n";
  // the columns follow metric_specs(): its per-suite metrics for each suite, then the row means
  std::vector<const MetricSpec*> per_suite, row_mean;
  for (const MetricSpec& spec : metric_specs())
    (spec.column == MetricSpec::Column::per_suite ? per_suite : row_mean).push_back(&spec);
  md << "| row | seeds |";
  for (const auto& s : suites) {
    md << " " << s;
    for (const MetricSpec* spec : per_suite) md << " " << spec->table_header << " |";
  }
  for (const MetricSpec* spec : row_mean) md << " " << spec->table_header << " |";
  md << "\n|---|---|";
  for (size_t i = 0; i < suites.size() * per_suite.size() + row_mean.size(); ++i) md << "---|";
  md << "\n";
  csv << "row,controller,category,seeds,episodes";
  for (const MetricSpec* spec : per_suite)
    csv << "," << spec->short_name << "," << spec->short_name << "_low," << spec->short_name << "_high";
  for (const MetricSpec* spec : per_suite) csv << "," << spec->short_name << "_seed_std";
  for (const MetricSpec* spec : row_mean) csv << "," << spec->csv_name;
  for (const MetricSpec* spec : per_suite) csv << ",paper_" << spec->short_name;
  csv << ",error\n";
  // the metric fields of a CSV line, between `episodes` and `error`
  const size_t metric_fields = 5 * per_suite.size() + row_mean.size();
  for (const auto& jr : table["rows"]) {
    const int seed_count = jr.contains("seeds") ? static_cast<int>(jr["seeds"].size()) : 0;
    md << "| " << jr["label"].get<std::string>() << " | " << (seed_count ? std::to_string(seed_count) : "-") << " |";
    std::vector<double> row_sums(row_mean.size(), 0.0);
    int row_n = 0;
    for (const auto& s : suites) {
      const auto& paper = jr["paper"];
      const bool has_paper = paper.is_object() && paper.contains(s);
      auto paper_cell = [&](const char* key, int precision) {
        return has_paper ? " (" + fixed(paper[s][key].get<double>(), precision) + ")" : std::string();
      };
      if (!jr["categories"].contains(s)) {
        for (size_t i = 0; i < per_suite.size(); ++i) md << " - |";
        csv << jr["name"].get<std::string>() << "," << jr["controller"].get<std::string>() << "," << s << ","
            // one comma short of the header (the error lands under paper_ms), as in the table.csv
            // files already written
            << seed_count << ",0" << std::string(metric_fields, ',') << "\"" << jr.value("error", std::string())
            << "\"\n";
        continue;
      }
      const auto& m = jr["categories"][s];
      const bool several = m.contains("seeds") && m["seeds"]["count"].get<int>() > 1;
      auto est = [&](const char* key, int precision) {
        const auto& e = m[key];
        return fixed(e["mean"].get<double>(), precision) +
               (several ? " ± " + fixed(m["seeds"][key]["std"].get<double>(), precision) : std::string()) + " [" +
               fixed(e["low"].get<double>(), precision) + ", " + fixed(e["high"].get<double>(), precision) + "]";
      };
      for (size_t i = 0; i < per_suite.size(); ++i)
        md << " " << est(per_suite[i]->key, per_suite[i]->table_precision) << paper_cell(per_suite[i]->short_name, 2)
           << " |";
      for (size_t i = 0; i < row_mean.size(); ++i) row_sums[i] += m[row_mean[i]->key]["mean"].get<double>();
      ++row_n;
      csv << jr["name"].get<std::string>() << "," << jr["controller"].get<std::string>() << "," << s << ","
          << seed_count << "," << m["episodes"].get<int>();
      for (const MetricSpec* spec : per_suite)
        csv << "," << m[spec->key]["mean"].get<double>() << "," << m[spec->key]["low"].get<double>() << ","
            << m[spec->key]["high"].get<double>();
      for (const MetricSpec* spec : per_suite) {
        csv << ",";
        if (m.contains("seeds")) csv << m["seeds"][spec->key]["std"].get<double>();
      }
      for (const MetricSpec* spec : row_mean) csv << "," << m[spec->key]["mean"].get<double>();
      for (const MetricSpec* spec : per_suite)
        csv << "," << (has_paper ? fixed(paper[s][spec->short_name].get<double>(), 2) : "");
      csv << ",\n";
    }
    for (size_t i = 0; i < row_mean.size(); ++i)
      md << " " << (row_n ? fixed(row_sums[i] / row_n, row_mean[i]->table_precision) : "-") << " |";
    md << "\n";
    if (jr.contains("error")) md << "| ↳ **" << jr["name"].get<std::string>() << " failed**: " << jr["error"].get<std::string>() << " |\n";
  }
  write_file_atomic(base.string() + ".md", md.str());
  write_file_atomic(base.string() + ".json", table.dump(2) + "\n");
  write_file_atomic(base.string() + ".csv", csv.str());
  return md.str();
}

std::filesystem::path row_run_dir(const std::filesystem::path& table_dir, const std::string& row,
                                  const TableRowRun& run, const std::string& suite) {
  return run.folder.empty() ? table_dir / "runs" / row / suite : table_dir / "runs" / row / run.folder / suite;
}

// routes_<suite>.png for each suite (records[suite][row]) and learning_curves.png into out_dir;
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
}  // namespace

namespace {
std::vector<TableRow> all_table_rows(const TableConfig& config) {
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
  return all_rows;
}

nlohmann::json row_identity(const TableRow& row) {
  nlohmann::json j = {{"name", row.name}, {"controller", row.controller}, {"config", row.config}};
  if (!row.method.empty()) {
    j["method"] = row.method, j["seeds"] = row.seeds, j["checkpoint_key"] = row.checkpoint_key, j["folder"] = table_row_folder(row);
    if (!row.student_base.empty()) j["student_base"] = row.student_base;
    if (!row.student_sensor.empty()) j["student_sensor"] = row.student_sensor;
    if (!row.student_guidance.empty()) j["student_guidance"] = row.student_guidance;
    if (!row.teacher_base.empty()) j["teacher_base"] = row.teacher_base;
  }
  return j;
}
}  // namespace

std::vector<TableRow> table_rows(const TableConfig& config) { return select_rows(all_table_rows(config), config.rows); }

std::filesystem::path table_baselines(const TableConfig& config) {
  return config.baselines_dir.empty() ? data_path("baselines") : config.baselines_dir;
}

TableResult run_table(const TableConfig& config, const ControllerRegistry& registry) {
  if (config.repeats < 1) throw InputError("--repeats must be >= 1");
  if (config.jobs < 1) throw InputError("--jobs must be >= 1");
  if (config.routes == 0 || config.routes < -1) throw InputError("--routes must be >= 1 (got " + std::to_string(config.routes) + ")");
  if (config.shard.count < 1 || config.shard.index < 0 || config.shard.index >= config.shard.count)
    throw InputError("--shard " + config.shard.name() + ": expected i/N with 0 <= i < N");
  const std::vector<TableRow> all_rows = all_table_rows(config);
  const std::vector<TableRow> rows = select_rows(all_rows, config.rows);
  const std::filesystem::path baselines = table_baselines(config);
  std::vector<std::vector<TableRowRun>> row_runs;
  for (const auto& row : rows) row_runs.push_back(table_row_runs(row, baselines));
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
  for (const auto& row : rows) identity_rows.push_back(row_identity(row));
  nlohmann::json identity = {{"kind", "table"}, {"name", name},       {"rows", identity_rows},
                             {"suites", config.suites}, {"routes", config.routes}, {"repeats", config.repeats},
                             {"seed", config.seed}, {"baselines", baselines.string()}};
  if (!config.shard.whole()) identity["shard"] = {{"index", config.shard.index}, {"count", config.shard.count}};
  const ProcessGroup group = process_group();
  const std::filesystem::path run_file = config.out_dir / "table_run.json";
  if (config.resume && config.overwrite) throw InputError("--resume and --overwrite: give one (continue the table, or replace it)");
  if (config.resume) {
    std::error_code ec;
    if (!std::filesystem::exists(run_file, ec))
      throw InputError("--resume " + config.out_dir.string() + ": no table_run.json there, so nothing to resume");
    const nlohmann::json recorded = JsonDocument::load(run_file).json();
    const nlohmann::json* info = recorded.contains("run") ? &recorded["run"] : nullptr;
    const nlohmann::json plugins =
        info && info->is_object() ? info->value("plugins", nlohmann::json()) : nlohmann::json();
    for (const auto& row : rows) require_recorded_controller(row.controller, registry, plugins, run_file.string());
    check_same_run(recorded, identity, run_file.string());
  } else if (group.rank == 0) {
    if (!config.overwrite) refuse_to_replace_run(config.out_dir, /*resumable=*/true);
    nlohmann::json recorded = identity;
    recorded["run"] = run_info();
    write_file_atomic(run_file, recorded.dump(2) + "\n");
  }

  TableResult result;
  result.secondary_rank = group.rank != 0;
  size_t table_episodes = 0;
  for (const auto& runs : row_runs)
    for (size_t n : suite_episodes) table_episodes += n * runs.size();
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
    nlohmann::json categories = nlohmann::json::object();
    std::string error;
    // the table's episode list: rows x runs (seeds) x suites x routes x repeats
    const size_t row_offset = offset;
    for (size_t v = 0; v < runs.size(); ++v)
      for (size_t k = 0; k < config.suites.size(); ++k) offset += suite_episodes[k];
    size_t run_offset = row_offset;
    std::vector<std::vector<std::vector<EpisodeRecord>>> got(config.suites.size(),
                                                             std::vector<std::vector<EpisodeRecord>>(runs.size()));
    std::vector<std::string> category(config.suites.size());
    std::vector<std::vector<char>> finished(config.suites.size(), std::vector<char>(runs.size(), 0));
    for (size_t v = 0; v < runs.size() && error.empty() && !result.partial; ++v) {
      for (size_t k = 0; k < config.suites.size() && !result.partial; ++k) {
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
      categories[category[k]] = category_json(runs, got[k]);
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
    for (size_t k = 0; k < suites.size(); ++k) {
      const std::string suite = suites.at(k).string();
      std::vector<std::vector<EpisodeRecord>> per_run;
      std::string category;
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
        category = r.summary["category"].get<std::string>();
        per_run.push_back(std::move(r.records));
      }
      if (!usable) break;
      if (per_run.size() != row_runs.size()) continue;
      jr["categories"][category] = category_json(row_runs, per_run);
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
  nlohmann::json recorded = identity;
  recorded["run"] = run_info();
  write_file_atomic(out / "table_run.json", recorded.dump(2) + "\n");
  const auto base = out / name;
  result.markdown = write_table_files(result.json, base);
  result.files_written = base.string() + ".{md,json,csv}";
  result.files_written += write_table_figures(out, baselines, identity["suites"].get<std::vector<std::string>>(),
                                              static_cast<int>(fields["routes"].integer(-1)), labels, names,
                                              curve_keys, records);
  return result;
}

}  // namespace offroad
