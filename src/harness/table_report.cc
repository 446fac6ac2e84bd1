#include "harness/table_report.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "core/paths.h"
#include "harness/metrics.h"
#include "harness/table_suites.h"

namespace offroad {

namespace {
/// `text` as one CSV field: in double quotes, its own double quotes doubled (RFC 4180).
std::string csv_quoted(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string fixed(double v, int precision) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(precision) << v;
  return os.str();
}

// metric_specs() by column: the per-suite metrics (one set of columns per suite), then the row means
struct MetricColumns {
  std::vector<const MetricSpec*> per_suite, row_mean;
};

MetricColumns metric_columns() {
  MetricColumns c;
  for (const MetricSpec& spec : metric_specs())
    (spec.column == MetricSpec::Column::per_suite ? c.per_suite : c.row_mean).push_back(&spec);
  return c;
}

// The report's sections: each view of table_suite_views() the table has (the large view's headline
// first, then the paper view) with its suites, then the other suites (title "").
std::vector<std::pair<std::string, std::vector<std::string>>> report_sections(const std::vector<std::string>& suites) {
  std::vector<std::pair<std::string, std::vector<std::string>>> sections;
  for (const TableSuiteView& view : table_suite_views()) {
    std::vector<std::string> in_view;
    for (const auto& s : suites)
      if (table_suite_view(s) == view.name) in_view.push_back(s);
    if (!in_view.empty()) sections.push_back({view.title, in_view});
  }
  std::vector<std::string> other;
  for (const auto& s : suites)
    if (table_suite_view(s).empty()) other.push_back(s);
  if (!other.empty()) sections.push_back({"", other});
  return sections;
}

// Whether the row was evaluated on suite `s`: its "suites" (a table from before the views lists
// none, and ran every suite).
bool row_evaluates(const nlohmann::json& jr, const std::string& s) {
  if (!jr.contains("suites")) return true;
  for (const auto& listed : jr["suites"])
    if (listed.get<std::string>() == s) return true;
  return false;
}

// One section of the report: the markdown table of `suites` (its rows those evaluated on any of
// them) and the csv lines of their cells.
void write_section(const nlohmann::json& table, const std::vector<std::string>& suites, const MetricColumns& columns,
                   std::ostringstream& md, std::ostringstream& csv) {
  const auto& [per_suite, row_mean] = columns;
  md << "| row | seeds |";
  for (const auto& s : suites) {
    md << " " << s;
    for (const MetricSpec* spec : per_suite) md << " " << spec->table_header << " |";
  }
  for (const MetricSpec* spec : row_mean) md << " " << spec->table_header << " |";
  md << "\n|---|---|";
  for (size_t i = 0; i < suites.size() * per_suite.size() + row_mean.size(); ++i) md << "---|";
  md << "\n";
  // the metric fields of a CSV line, between `episodes` and `error`
  const size_t metric_fields = 5 * per_suite.size() + row_mean.size();
  for (const auto& jr : table["rows"]) {
    if (std::none_of(suites.begin(), suites.end(), [&](const std::string& s) { return row_evaluates(jr, s); })) continue;
    const int seed_count = jr.contains("seeds") ? static_cast<int>(jr["seeds"].size()) : 0;
    md << "| " << jr["label"].get<std::string>() << " | " << (seed_count ? std::to_string(seed_count) : "-") << " |";
    std::vector<double> row_sums(row_mean.size(), 0.0);
    int row_n = 0;
    for (const auto& s : suites) {
      if (!row_evaluates(jr, s)) {
        for (size_t i = 0; i < per_suite.size(); ++i) md << " |";
        continue;
      }
      const auto& paper = jr["paper"];
      const bool has_paper = paper.is_object() && paper.contains(s);
      auto paper_cell = [&](const char* key, int precision) {
        return has_paper ? " (" + fixed(paper[s][key].get<double>(), precision) + ")" : std::string();
      };
      if (!jr["categories"].contains(s)) {
        for (size_t i = 0; i < per_suite.size(); ++i) md << " - |";
        // the metric fields empty, the error in the last column
        csv << jr["name"].get<std::string>() << "," << jr["controller"].get<std::string>() << "," << s << ","
            << seed_count << ",0" << std::string(metric_fields + 1, ',') << csv_quoted(jr.value("error", std::string()))
            << "\n";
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
}
}  // namespace

nlohmann::json paper_numbers(const nlohmann::json& paper_tables, const nlohmann::json& ref) {
  if (ref.is_null()) return nullptr;
  const auto table = ref.value("table", "");
  if (!paper_tables.contains(table)) return nullptr;
  for (const auto& row : paper_tables[table])
    if (row.value("planner", "") == ref.value("planner", "") && row.value("controller", "") == ref.value("controller", ""))
      return row;
  return nullptr;
}

std::string unusable_row_reason(const std::vector<EpisodeRecord>& records) {
  if (records.empty()) return {};
  for (const EpisodeRecord& r : records)
    if (r.outcome != Outcome::controller_error) return {};
  return "every episode ended as controller_error (" + records.front().route + ": " + records.front().detail + ")";
}

nlohmann::json table_cell_json(const std::vector<TableRowRun>& runs, const std::vector<std::vector<EpisodeRecord>>& per_run) {
  // the interval resamples the routes, and a learned row's seeds with them (docs/metrics.md)
  nlohmann::json j = to_json(compute_metrics(per_run));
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
  std::ostringstream md, csv;
  const auto& run = table["run"];
  md << "# offroad-bench comparison table\n\n"
     << "- revision `" << run["git_revision"].get<std::string>() << "`, " << run["date"].get<std::string>() << "\n"
     << "- machine: " << run["machine"].get<std::string>() << "\n"
     << "- command: `" << run["command"].get<std::string>() << "`\n"
     << "- " << repeats << " episode(s) per route; intervals are 95% cluster-bootstrap intervals with the route as "
     << "the unit (repeats of a route are one unit; sr's is at least the Wilson interval over the routes); "
     << "a learned row with several seeds shows the mean ± std across seeds, then the interval resampling "
     << "seeds and routes together (docs/metrics.md); paper numbers (BeamNG) in parentheses: compare shapes, "
     << "not values.\n\n";
  const MetricColumns columns = metric_columns();
  const auto& [per_suite, row_mean] = columns;
  csv << "row,controller,category,seeds,episodes";
  for (const MetricSpec* spec : per_suite)
    csv << "," << spec->short_name << "," << spec->short_name << "_low," << spec->short_name << "_high";
  for (const MetricSpec* spec : per_suite) csv << "," << spec->short_name << "_seed_std";
  for (const MetricSpec* spec : row_mean) csv << "," << spec->csv_name;
  for (const MetricSpec* spec : per_suite) csv << ",paper_" << spec->short_name;
  csv << ",error\n";
  const auto sections = report_sections(table["suites"].get<std::vector<std::string>>());
  for (size_t i = 0; i < sections.size(); ++i) {
    const auto& [title, suites] = sections[i];
    if (!title.empty() || sections.size() > 1) md << "## " << (title.empty() ? "Other suites" : title) << "\n\n";
    write_section(table, suites, columns, md, csv);
    if (i + 1 < sections.size()) md << "\n";
  }
  write_file_atomic(base.string() + ".md", md.str());
  write_file_atomic(base.string() + ".json", table.dump(2) + "\n");
  write_file_atomic(base.string() + ".csv", csv.str());
  return md.str();
}

}  // namespace offroad
