#include "pipeline/scaling.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "core/paths.h"
#include "harness/plot.h"
#include "harness/table.h"
#include "harness/table_rows.h"
#include "learning/training_options.h"
#include "nn/checkpoint.h"
#include "offroad/error.h"

namespace offroad {

namespace fs = std::filesystem;

namespace {

fs::path with_suffix(const fs::path& prefix, const std::string& suffix) {
  return prefix.parent_path() / (prefix.filename().string() + suffix);
}

// "262k", "1.05M"
std::string steps_text(long long steps) {
  char buf[32];
  if (steps >= 1'000'000)
    std::snprintf(buf, sizeof buf, "%.3gM", steps / 1e6);
  else if (steps >= 1000)
    std::snprintf(buf, sizeof buf, "%.3gk", steps / 1e3);
  else
    std::snprintf(buf, sizeof buf, "%lld", steps);
  return buf;
}

std::string fixed(double v, int precision) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", precision, v);
  return buf;
}

// the items joined by `separator`
template <typename T, typename Text>
std::string joined(const std::vector<T>& items, const std::string& separator, const Text& text) {
  std::string out;
  for (size_t k = 0; k < items.size(); ++k) {
    if (k) out += separator;
    out += text(items[k]);
  }
  return out;
}

double mean_of(const std::vector<double>& values) {
  double sum = 0.0;
  for (double v : values) sum += v;
  return values.empty() ? 0.0 : sum / values.size();
}

const TableRow& bundled_row(const std::vector<TableRow>& rows, const std::string& name, const char* what) {
  for (const auto& r : rows)
    if (r.name == name) return r;
  throw InputError("scaling: no " + std::string(what) + " row '" + name + "' in baselines/rows.json");
}

std::string generated_name(const std::string& row, long long steps) { return row + "@" + std::to_string(steps); }

fs::path relative_to(const fs::path& file, const fs::path& folder) {
  std::error_code ec;
  const fs::path a = fs::absolute(file, ec), b = fs::absolute(folder, ec);
  const fs::path r = a.lexically_relative(b);
  return r.empty() ? a : r;
}

}  // namespace

std::map<long long, double> training_hours(const fs::path& run_folder) {
  std::map<long long, double> out;
  std::ifstream in(run_folder / "training.csv");
  if (!in) return out;
  std::string line;
  if (!std::getline(in, line)) return out;
  const auto split = [](const std::string& text) {
    std::vector<std::string> cells;
    std::stringstream ss(text);
    for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(cell);
    return cells;
  };
  const std::vector<std::string> header = split(line);
  int steps_col = -1, wall_col = -1;
  for (size_t k = 0; k < header.size(); ++k) {
    if (header[k] == "env_steps") steps_col = static_cast<int>(k);
    if (header[k] == "wall_time_s") wall_col = static_cast<int>(k);
  }
  if (steps_col < 0 || wall_col < 0) return out;
  double offset = 0.0, previous = 0.0;
  while (std::getline(in, line)) {
    const std::vector<std::string> cells = split(line);
    if (static_cast<int>(cells.size()) <= std::max(steps_col, wall_col)) continue;
    try {
      const long long steps = std::stoll(cells[static_cast<size_t>(steps_col)]);
      const double wall = std::stod(cells[static_cast<size_t>(wall_col)]);
      if (wall < previous) offset += previous;  // a resumed segment's clock starts again
      previous = wall;
      out[steps] = (offset + wall) / 3600.0;
    } catch (const std::exception&) {
      continue;  // a row without numbers (e.g. an empty timing cell) gives no time
    }
  }
  return out;
}

std::vector<ScalingCheckpoint> scaling_checkpoints(const fs::path& run_folder) {
  std::error_code ec;
  if (!fs::is_directory(run_folder, ec)) throw InputError("scaling: " + run_folder.string() + ": no such run folder");
  const std::map<long long, double> hours = training_hours(run_folder);
  const auto hours_at = [&](long long steps) {
    auto it = hours.upper_bound(steps);
    return it == hours.begin() ? 0.0 : std::prev(it)->second;
  };
  std::vector<ScalingCheckpoint> out;
  const auto read = [&](const fs::path& file, long long steps) {
    ScalingCheckpoint c;
    c.file = file;
    try {
      const nn::CheckpointReader reader(file);
      c.seed = reader.metadata().seed;
      c.env_steps = steps >= 0 ? steps : reader.metadata().steps;
    } catch (const InputError& e) {
      throw InputError("scaling: " + std::string(e.what()));
    }
    c.train_hours = hours_at(c.env_steps);
    return c;
  };
  for (const auto& [steps, file] : learning::kept_checkpoints(run_folder)) out.push_back(read(file, steps));
  const fs::path final_file = run_folder / "policy.ckpt";
  if (fs::exists(final_file, ec)) {
    const ScalingCheckpoint last = read(final_file, -1);
    if (std::none_of(out.begin(), out.end(), [&](const ScalingCheckpoint& c) { return c.env_steps == last.env_steps; }))
      out.push_back(last);
  }
  if (out.empty())
    throw InputError("scaling: " + run_folder.string() + " holds no checkpoint (checkpoints/policy-<steps>.ckpt or policy.ckpt)");
  for (const auto& c : out)
    if (c.seed != out.front().seed)
      throw InputError("scaling: " + run_folder.string() + ": its checkpoints are of seeds " + std::to_string(out.front().seed) +
                       " and " + std::to_string(c.seed) + " (" + c.file.string() + "); one run has one seed");
  std::sort(out.begin(), out.end(),
            [](const ScalingCheckpoint& a, const ScalingCheckpoint& b) { return a.env_steps < b.env_steps; });
  return out;
}

PlateauVerdict plateau_verdict(const std::vector<std::pair<long long, double>>& curve, double max_gain) {
  PlateauVerdict v;
  if (curve.empty()) return v;
  v.best_steps = curve.front().first;
  v.best_success = curve.front().second;
  for (const auto& [steps, success] : curve)
    if (success > v.best_success) v.best_steps = steps, v.best_success = success;
  if (curve.size() < 3) return v;
  const double cut = curve.back().first * 2.0 / 3.0;
  double before = -std::numeric_limits<double>::infinity(), last = before;
  for (const auto& [steps, success] : curve) {
    double& part = steps <= cut ? before : last;
    part = std::max(part, success);
  }
  if (!std::isfinite(before) || !std::isfinite(last)) return v;
  v.gain = last - before;
  v.status = v.gain <= max_gain + 1e-12 ? PlateauVerdict::Status::plateau : PlateauVerdict::Status::improving;
  return v;
}

const char* status_name(PlateauVerdict::Status status) {
  switch (status) {
    case PlateauVerdict::Status::plateau: return "plateau";
    case PlateauVerdict::Status::improving: return "still improving";
    case PlateauVerdict::Status::too_short: return "too few checkpoints";
  }
  return "?";
}

nlohmann::json scaling_rows(const ScalingConfig& config, const fs::path& rows_folder) {
  if (config.runs.empty()) throw InputError("scaling: no runs (--runs ROW=DIR ...)");
  const std::vector<TableRow> bundled = load_table_rows();
  // row -> steps -> seed -> checkpoint, rows in the order they are first named
  std::vector<std::string> order;
  std::map<std::string, std::map<long long, std::map<uint64_t, fs::path>>> grouped;
  std::map<std::string, std::map<uint64_t, fs::path>> seen;  // row -> seed -> run folder
  for (const ScalingRun& run : config.runs) {
    const TableRow& r = bundled_row(bundled, run.row, "learned");
    if (r.method.empty()) throw InputError("scaling: row '" + run.row + "' is no learned row (it has no method)");
    const std::vector<ScalingCheckpoint> checkpoints = scaling_checkpoints(run.folder);
    const uint64_t seed = checkpoints.front().seed;
    if (auto it = seen[run.row].find(seed); it != seen[run.row].end())
      throw InputError("scaling: " + run.folder.string() + " and " + it->second.string() + " are both seed " +
                       std::to_string(seed) + " of row '" + run.row + "'");
    seen[run.row][seed] = run.folder;
    if (std::find(order.begin(), order.end(), run.row) == order.end()) order.push_back(run.row);
    for (const ScalingCheckpoint& c : checkpoints) grouped[run.row][c.env_steps][seed] = c.file;
  }
  nlohmann::json rows = nlohmann::json::array();
  for (const std::string& name : order) {
    const TableRow& r = bundled_row(bundled, name, "learned");
    for (const auto& [steps, by_seed] : grouped[name]) {
      nlohmann::json files = nlohmann::json::object();
      for (const auto& [seed, file] : by_seed) files[std::to_string(seed)] = relative_to(file, rows_folder).generic_string();
      rows.push_back({{"name", generated_name(name, steps)},
                      {"label", r.label + " @ " + steps_text(steps)},
                      {"controller", r.controller},
                      {"config", r.config},
                      {"sets", {"scaling"}},
                      {"paper", nullptr},
                      {"method", r.method},
                      {"checkpoint_key", r.checkpoint_key},
                      {"folder", table_row_folder(r)},
                      {"checkpoints", files}});
    }
  }
  for (const auto& name : config.references) bundled_row(bundled, name, "reference");
  return {{"about", "Generated by `offroad scaling` (pipeline/scaling.h): each training run's kept checkpoints, one row "
                    "per row and step count, its seeds the runs that kept a checkpoint at those steps."},
          {"rows", rows}};
}

ScalingResult run_scaling(const ScalingConfig& config, const ControllerRegistry& registry) {
  if (config.validation_suite.empty()) throw InputError("scaling: a validation suite is needed to choose checkpoints on");
  const std::string stem = fs::path(config.validation_suite).stem().string();
  if (stem.size() >= 5 && stem.compare(stem.size() - 5, 5, "-test") == 0)
    throw InputError("scaling: --validation " + config.validation_suite +
                     " is a test suite; checkpoints are chosen on validation routes, never on test routes");
  for (const auto& s : config.test_suites)
    if (s == config.validation_suite)
      throw InputError("scaling: " + s + " is both the validation suite and a test suite");
  if (!(config.plateau_gain >= 0.0 && config.plateau_gain <= 1.0))
    throw InputError("scaling: --plateau-gain " + std::to_string(config.plateau_gain) + " outside [0, 1]");

  const fs::path runs_dir = with_suffix(config.out, "-runs");
  const nlohmann::json rows = scaling_rows(config, runs_dir);
  std::vector<std::string> suites = {config.validation_suite};
  for (const auto& s : config.test_suites) suites.push_back(s);
  const TableResult t = run_generated_table(config, rows, config.references, suites, runs_dir, "scaling", registry);
  ScalingResult result;
  result.take(t);
  if (t.partial || t.secondary_rank) return result;

  // the generated rows' meaning, from the config (the table lists its rows as the rows file does)
  std::map<std::string, std::pair<std::string, long long>> generated;  // name -> (row, steps)
  std::map<std::string, std::map<uint64_t, double>> hours_of;          // name -> seed -> hours
  for (const ScalingRun& run : config.runs)
    for (const ScalingCheckpoint& c : scaling_checkpoints(run.folder)) {
      generated[generated_name(run.row, c.env_steps)] = {run.row, c.env_steps};
      hours_of[generated_name(run.row, c.env_steps)][c.seed] = c.train_hours;
    }
  for (const auto& jr : t.json.at("rows")) {
    const std::string name = jr.at("name").get<std::string>();
    if (!jr.contains("categories")) continue;  // a failed row: named below the tables
    const auto& cells = jr.at("categories");
    const bool reference = std::find(config.references.begin(), config.references.end(), name) != config.references.end();
    if (reference) {
      for (const auto& s : suites)
        if (cells.contains(s)) result.references[name][s] = estimate_from_json(cells.at(s).at("success_rate"));
      continue;
    }
    const auto g = generated.find(name);
    if (g == generated.end()) continue;
    ScalingPoint p;
    p.row = g->second.first;
    p.name = name;
    p.env_steps = g->second.second;
    for (const auto& s : suites) {
      if (!cells.contains(s)) continue;
      const auto& c = cells.at(s);
      p.success[s] = estimate_from_json(c.at("success_rate"));
      p.completion[s] = estimate_from_json(c.at("completion"));
      std::vector<double> per_seed;
      if (c.contains("seeds")) {
        per_seed = c.at("seeds").at("success_rate").at("per_seed").get<std::vector<double>>();
        if (p.seeds.empty()) p.seeds = c.at("seeds").at("seed").get<std::vector<uint64_t>>();
      }
      p.seed_success[s] = per_seed;
    }
    for (uint64_t seed : p.seeds) p.seed_hours.push_back(hours_of[name][seed]);
    result.points.push_back(std::move(p));
  }
  std::stable_sort(result.points.begin(), result.points.end(), [&](const ScalingPoint& a, const ScalingPoint& b) {
    if (a.row != b.row) {
      const auto rank = [&](const std::string& row) {
        for (size_t k = 0; k < config.runs.size(); ++k)
          if (config.runs[k].row == row) return k;
        return config.runs.size();
      };
      return rank(a.row) < rank(b.row);
    }
    return a.env_steps < b.env_steps;
  });

  // each run's validation curve and its verdict
  for (const ScalingRun& run : config.runs) {
    const std::vector<ScalingCheckpoint> checkpoints = scaling_checkpoints(run.folder);
    ScalingResult::RunVerdict v;
    v.row = run.row;
    v.seed = checkpoints.front().seed;
    v.folder = run.folder;
    v.last_steps = checkpoints.back().env_steps;
    std::vector<std::pair<long long, double>> curve;
    for (const ScalingPoint& p : result.points) {
      if (p.row != run.row) continue;
      const auto s = p.seed_success.find(config.validation_suite);
      if (s == p.seed_success.end()) continue;
      for (size_t k = 0; k < p.seeds.size() && k < s->second.size(); ++k)
        if (p.seeds[k] == v.seed) curve.emplace_back(p.env_steps, s->second[k]);
    }
    v.verdict = plateau_verdict(curve, config.plateau_gain);
    result.verdicts.push_back(v);
  }

  // the report
  std::string md = "# Success against training length\n\n";
  md += "Generated by `offroad scaling` (docs/learning.md, \"Kept checkpoints and the scaling curves\"): every kept "
        "checkpoint of each run on the validation suite `" + config.validation_suite + "` (where checkpoints are "
        "chosen) and the test suites. A cell pools the seeds that kept a checkpoint at those steps; 95% intervals "
        "(cluster bootstrap over routes and seeds); the per-seed values follow it.";
  if (config.routes > 0) md += " First " + std::to_string(config.routes) + " routes of each suite.";
  md += "\n\n## Checkpoint choice on " + config.validation_suite + "\n\n";
  md += "A run has plateaued when the best validation success of its last third of steps is at most " +
        fixed(config.plateau_gain, 2) + " above the best before it.\n\n";
  md += "| row | seed | run | trained to | chosen checkpoint | its validation success | gain in the last third | status |\n";
  md += "|---|---|---|---|---|---|---|---|\n";
  for (const auto& v : result.verdicts)
    md += "| " + v.row + " | " + std::to_string(v.seed) + " | `" + v.folder.generic_string() + "` | " +
          steps_text(v.last_steps) + " | " + steps_text(v.verdict.best_steps) + " | " + fixed(v.verdict.best_success, 2) +
          " | " + (v.verdict.status == PlateauVerdict::Status::too_short ? std::string("-") : fixed(v.verdict.gain, 2)) +
          " | " + status_name(v.verdict.status) + " |\n";
  for (const auto& s : suites) {
    md += "\n## " + fs::path(s).stem().string() + (s == config.validation_suite ? " (validation)" : "") + "\n\n";
    md += "| row | env steps | training hours | seeds | success rate | per seed | completion |\n|---|---|---|---|---|---|---|\n";
    for (const ScalingPoint& p : result.points) {
      if (!p.success.count(s)) continue;
      const std::string seeds = joined(p.seeds, ", ", [](uint64_t v) { return std::to_string(v); });
      const std::string per_seed = joined(p.seed_success.at(s), " / ", [](double v) { return fixed(v, 2); });
      const double mean_hours = mean_of(p.seed_hours);
      md += "| " + p.row + " | " + std::to_string(p.env_steps) + " | " + fixed(mean_hours, 2) + " | " + seeds + " | " +
            estimate_text(p.success.at(s), 2) + " | " + per_seed + " | " + estimate_text(p.completion.at(s), 2) + " |\n";
    }
    for (const auto& [name, cells] : result.references)
      if (cells.count(s)) md += "| " + name + " (reference) | - | - | - | " + estimate_text(cells.at(s), 2) + " | - | - |\n";
  }
  std::string csv = "row,name,env_steps,train_hours,seeds,suite,sr,sr_low,sr_high,cp,cp_low,cp_high,sr_per_seed\n";
  for (const ScalingPoint& p : result.points)
    for (const auto& s : suites) {
      if (!p.success.count(s)) continue;
      const std::string seeds = joined(p.seeds, ";", [](uint64_t v) { return std::to_string(v); });
      const std::string per_seed = joined(p.seed_success.at(s), ";", [](double v) { return fixed(v, 4); });
      const double mean_hours = mean_of(p.seed_hours);
      const Estimate &e = p.success.at(s), &c = p.completion.at(s);
      char line[640];
      std::snprintf(line, sizeof line, "%s,%s,%lld,%.4f,%s,%s,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%s\n", p.row.c_str(),
                    p.name.c_str(), p.env_steps, mean_hours, seeds.c_str(), s.c_str(), e.mean, e.low, e.high, c.mean,
                    c.low, c.high, per_seed.c_str());
      csv += line;
    }
  for (const auto& [name, cells] : result.references)
    for (const auto& [s, e] : cells) {
      char line[320];
      std::snprintf(line, sizeof line, "%s,%s,,,,%s,%.4f,%.4f,%.4f,,,,\n", name.c_str(), name.c_str(), s.c_str(), e.mean,
                    e.low, e.high);
      csv += line;
    }
  for (const auto& jr : t.json.at("rows"))
    if (jr.contains("error"))
      md += "\nFailed: " + jr.at("name").get<std::string>() + ": " + jr.at("error").get<std::string>() + "\n";
  const fs::path md_file = with_suffix(config.out, ".md"), csv_file = with_suffix(config.out, ".csv"),
                 png_file = with_suffix(config.out, ".png"), hours_file = with_suffix(config.out, "-hours.png");
  write_file_atomic(md_file, md);
  write_file_atomic(csv_file, csv);
  result.files_written = md_file.string() + ", " + csv_file.string();
  if (!result.points.empty()) {
    write_scaling_figure(result, suites, false, png_file);
    write_scaling_figure(result, suites, true, hours_file);
    result.files_written += ", " + png_file.string() + ", " + hours_file.string();
  }
  result.markdown = md;
  return result;
}

void write_scaling_figure(const ScalingResult& result, const std::vector<std::string>& suites, bool by_hours,
                          const fs::path& file) {
  if (result.points.empty()) throw InputError("scaling figure: no points to draw");
  // x: log2 of the env steps (a tick per doubling), or hours from 0
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const ScalingPoint& p : result.points) {
    if (by_hours) {
      for (double h : p.seed_hours) hi = std::max(hi, h);
      lo = 0.0;
    } else {
      lo = std::min(lo, std::log2(std::max(1.0, double(p.env_steps))));
      hi = std::max(hi, std::log2(std::max(1.0, double(p.env_steps))));
    }
  }
  const double x0 = by_hours ? 0.0 : std::floor(lo);
  const double x1 = by_hours ? std::max(hi * 1.05, 1e-3) : std::max(x0 + 1, std::ceil(hi));
  const double x_max = x1 - x0;
  const auto x_of = [&](long long steps, double hours) {
    return by_hours ? hours : std::log2(std::max(1.0, double(steps))) - x0;
  };
  std::vector<std::string> rows;
  for (const ScalingPoint& p : result.points)
    if (std::find(rows.begin(), rows.end(), p.row) == rows.end()) rows.push_back(p.row);

  const int columns = suites.size() > 1 ? 2 : 1;
  const int panel_rows = static_cast<int>((suites.size() + columns - 1) / columns);
  const int panel_w = 620, panel_h = 380, left = 70, gap_x = 40, gap_y = 90, bottom = 60;
  const int width = left + columns * panel_w + (columns - 1) * gap_x + 30;
  std::vector<plot::LegendEntry> legend;
  for (size_t i = 0; i < rows.size(); ++i) {
    const cv::Scalar colour = plot::colour(i);
    legend.push_back({rows[i] + " (seeds thin, their pooled success thick)", [colour](cv::Mat& img, cv::Point at) {
                        cv::line(img, at + cv::Point(0, 7), at + cv::Point(24, 7), colour, 3, cv::LINE_AA);
                      }});
  }
  size_t ref_index = rows.size();
  for (const auto& [name, cells] : result.references) {
    const cv::Scalar colour = plot::colour(ref_index++);
    legend.push_back({name + " (reference)", [colour](cv::Mat& img, cv::Point at) {
                        for (int x = 0; x < 24; x += 8) cv::line(img, at + cv::Point(x, 7), at + cv::Point(x + 4, 7), colour, 2);
                      }});
  }
  const int legend_top = 48;
  const int top = legend_top + plot::flow_legend(nullptr, legend, {left, legend_top}, width - left - 30) + 40;
  cv::Mat image(top + panel_rows * panel_h + (panel_rows - 1) * gap_y + bottom, width, CV_8UC3, plot::kWhite);
  const double x_step = by_hours ? plot::nice_step(x_max, 6) : 1.0;
  const auto tick_text = [&](double x) {
    if (by_hours) return plot::tick_label(x, x_step);
    return steps_text(std::llround(std::exp2(x0 + x)));
  };
  for (size_t panel = 0; panel < suites.size(); ++panel) {
    const std::string& suite = suites[panel];
    const int px = left + static_cast<int>(panel % columns) * (panel_w + gap_x);
    const int py = top + static_cast<int>(panel / columns) * (panel_h + gap_y);
    const plot::Axes axes{{px, py, panel_w, panel_h}, x_max, -0.02, 1.02, x_step, 0.2};
    plot::draw_axes(image, axes, "Success rate, " + fs::path(suite).stem().string(),
                    by_hours ? "training hours (wall clock, summed over the run's segments)" : "env steps (log scale)",
                    tick_text);
    for (size_t i = 0; i < rows.size(); ++i) {
      const cv::Scalar colour = plot::colour(i);
      std::vector<const ScalingPoint*> points;
      for (const ScalingPoint& p : result.points)
        if (p.row == rows[i] && p.success.count(suite)) points.push_back(&p);
      // each seed thin: the seeds in the order of their first checkpoint
      std::set<uint64_t> seeds;
      for (const ScalingPoint* p : points) seeds.insert(p->seeds.begin(), p->seeds.end());
      for (uint64_t seed : seeds) {
        plot::Series line;
        for (const ScalingPoint* p : points)
          for (size_t k = 0; k < p->seeds.size(); ++k)
            if (p->seeds[k] == seed && k < p->seed_success.at(suite).size()) {
              line.xs.push_back(x_of(p->env_steps, k < p->seed_hours.size() ? p->seed_hours[k] : 0.0));
              line.ys.push_back(p->seed_success.at(suite)[k]);
            }
        plot::draw_series(image, axes, line, plot::lighter(colour, 0.45), 1);
      }
      // the pooled success thick, with its interval
      plot::Series pooled;
      for (const ScalingPoint* p : points) {
        const double x = x_of(p->env_steps, mean_of(p->seed_hours));
        const Estimate& e = p->success.at(suite);
        cv::line(image, axes.at(x, e.low), axes.at(x, e.high), plot::lighter(colour, 0.3), 2, cv::LINE_AA);
        cv::circle(image, axes.at(x, e.mean), 4, colour, cv::FILLED, cv::LINE_AA);
        pooled.xs.push_back(x);
        pooled.ys.push_back(e.mean);
      }
      plot::draw_series(image, axes, pooled, colour, 3);
    }
    size_t r = rows.size();
    for (const auto& [name, cells] : result.references) {
      const cv::Scalar colour = plot::colour(r++);
      if (!cells.count(suite)) continue;
      const double y = cells.at(suite).mean;
      for (double x = 0.0; x < x_max; x += x_max / 60.0)
        cv::line(image, axes.at(x, y), axes.at(std::min(x_max, x + x_max / 120.0), y), colour, 2, cv::LINE_AA);
    }
  }
  plot::put_text(image, by_hours ? "Success rate against training hours" : "Success rate against env steps", {left, 32}, 0.7);
  plot::flow_legend(&image, legend, {left, legend_top}, width - left - 30);
  plot::write_png(image, file);
}

}  // namespace offroad
