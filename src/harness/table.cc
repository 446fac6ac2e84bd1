#include "harness/table.h"

#include <chrono>
#include <cstdio>
#include <iomanip>
#include <sstream>

#include "core/json_reader.h"
#include "core/paths.h"
#include "harness/evaluation.h"
#include "harness/run_info.h"
#include "offroad/error.h"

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

TableResult run_table(const TableConfig& config, const ControllerRegistry& registry) {
  if (config.repeats < 1) throw InputError("--repeats must be >= 1");
  if (config.jobs < 1) throw InputError("--jobs must be >= 1");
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

  TableResult result;
  nlohmann::json json_rows = nlohmann::json::array();
  const auto start = std::chrono::steady_clock::now();
  size_t done = 0;
  for (const auto& row : rows) {
    nlohmann::json jr = {{"name", row.name}, {"label", row.label}, {"controller", row.controller},
                         {"config", row.config}, {"paper", paper_numbers(paper_tables, row.paper)}};
    nlohmann::json categories = nlohmann::json::object();
    std::string error;
    for (const auto& suite : config.suites) {
      try {
        EvalConfig eval;
        eval.controller = row.controller;
        eval.controller_config = row.config;
        eval.suite = suite;
        eval.routes = config.routes;
        eval.repeats = config.repeats;
        eval.seed = config.seed;
        eval.jobs = config.jobs;
        eval.out_dir = config.out_dir / "runs" / row.name / suite;
        eval.progress = false;
        const EvalResult r = run_evaluation(eval, registry);
        categories[r.summary["category"].get<std::string>()] = to_json(r.metrics);
      } catch (const std::exception& e) {
        error = e.what();
        break;
      }
    }
    ++done;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::fprintf(stderr, "[table %zu/%zu rows] %s %s  (elapsed %.0fs, eta %.0fs)\n", done, rows.size(), row.name.c_str(),
                 error.empty() ? "done" : ("FAILED: " + error).c_str(), elapsed,
                 elapsed / done * (rows.size() - done));
    jr["categories"] = categories;
    if (!error.empty()) {
      jr["error"] = error;
      ++result.failed_rows;
    }
    json_rows.push_back(jr);
  }
  result.json = {{"run", run_info()},
                 {"repeats", config.repeats},
                 {"routes_per_suite", config.routes},
                 {"seed", config.seed},
                 {"suites", config.suites},
                 {"rows", json_rows}};

  // markdown and csv
  std::ostringstream md, csv;
  const auto& run = result.json["run"];
  md << "# offroad-bench comparison table\n\n"
     << "- revision `" << run["git_revision"].get<std::string>() << "`, " << run["date"].get<std::string>() << "\n"
     << "- machine: " << run["machine"].get<std::string>() << "\n"
     << "- command: `" << run["command"].get<std::string>() << "`\n"
     << "- " << config.repeats << " episode(s) per route; intervals are 95% (Wilson for sr, Student-t otherwise); "
     << "paper numbers (BeamNG) in parentheses: compare shapes, not values.\n\n";
  md << "| row |";
  for (const auto& s : config.suites) md << " " << s << " sr | cp | ms |";
  md << " ti (ms) |\n|---|";
  for (size_t i = 0; i < config.suites.size(); ++i) md << "---|---|---|";
  md << "---|\n";
  csv << "row,controller,category,episodes,sr,sr_low,sr_high,cp,cp_low,cp_high,ms,ms_low,ms_high,ti_ms,paper_sr,paper_cp,"
         "paper_ms,error\n";
  for (const auto& jr : json_rows) {
    md << "| " << jr["label"].get<std::string>() << " |";
    double ti_sum = 0;
    int ti_n = 0;
    for (const auto& s : config.suites) {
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
  result.markdown = md.str();
  std::string name = config.name;
  if (name.empty()) {
    bool is_set = false;
    for (const auto& r : all_rows)
      for (const auto& s : r.sets) is_set = is_set || s == config.rows;
    name = config.rows.empty() || config.rows == "all" ? "table" : is_set ? config.rows : "table_custom";
    for (auto& c : name)
      if (c == '-') c = '_';
  }
  const auto base = config.out_dir / name;
  write_file_atomic(base.string() + ".md", result.markdown);
  write_file_atomic(base.string() + ".json", result.json.dump(2) + "\n");
  write_file_atomic(base.string() + ".csv", csv.str());
  result.files_written = base.string() + ".{md,json,csv}";
  return result;
}

}  // namespace offroad
