#include "harness/figures.h"

#include <algorithm>
#include <cmath>
#include <cctype>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "core/paths.h"
#include "harness/plot.h"
#include "offroad/error.h"
#include "terrain/generator.h"

namespace offroad {

namespace {

namespace fs = std::filesystem;

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// --- route maps ------------------------------------------------------------------------------

constexpr int kPad = 12, kCaption = 22, kTitle = 34;

bool finished_ok(const EpisodeRecord& r) { return r.outcome == Outcome::success; }

// The index of `record`'s route in `suite`, or -1.
int route_of(const Suite& suite, const EpisodeRecord& record) {
  const int n = static_cast<int>(suite.routes.size());
  if (record.route_index >= 0 && record.route_index < n && suite.routes[record.route_index].id == record.route)
    return record.route_index;
  for (int i = 0; i < n; ++i)
    if (suite.routes[i].id == record.route) return i;
  return -1;
}

// A square window around the route's start, goal and reference path, `margin` beyond them.
MapWindow route_window(const Route& route, double margin) {
  double x0 = std::min(route.start.x, route.goal.x - route.goal_radius), x1 = std::max(route.start.x, route.goal.x + route.goal_radius);
  double y0 = std::min(route.start.y, route.goal.y - route.goal_radius), y1 = std::max(route.start.y, route.goal.y + route.goal_radius);
  for (const Vec2& p : route.reference_path) {
    x0 = std::min(x0, p.x), x1 = std::max(x1, p.x);
    y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
  }
  const double half = 0.5 * std::max(x1 - x0, y1 - y0) + margin;
  const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
  return {cx - half, cy - half, cx + half, cy + half};
}

void draw_trajectory(cv::Mat& image, const MapProjection& proj, const EpisodeRecord& record, const cv::Scalar& colour) {
  if (record.trajectory.empty()) return;
  const int shift = 4;
  std::vector<cv::Point> line;
  for (const Vec2& p : record.trajectory) line.push_back(proj.fixed_point(p, shift));
  // a dark edge keeps light colours visible on light terrain
  cv::polylines(image, line, false, plot::kInk, 5, cv::LINE_AA, shift);
  cv::polylines(image, line, false, colour, 3, cv::LINE_AA, shift);
  const cv::Point end = line.back();
  if (finished_ok(record)) {
    cv::circle(image, end, 6 << shift, colour, cv::FILLED, cv::LINE_AA, shift);
    cv::circle(image, end, 6 << shift, plot::kInk, 1, cv::LINE_AA, shift);
  } else {
    const int d = 6 << shift;
    for (int pass = 0; pass < 2; ++pass) {
      const cv::Scalar& c = pass == 0 ? plot::kInk : colour;
      const int thick = pass == 0 ? 5 : 3;
      cv::line(image, end + cv::Point(-d, -d), end + cv::Point(d, d), c, thick, cv::LINE_AA, shift);
      cv::line(image, end + cv::Point(-d, d), end + cv::Point(d, -d), c, thick, cv::LINE_AA, shift);
    }
  }
}

std::vector<plot::LegendEntry> route_map_legend(const Suite& suite, const std::vector<std::string>& labels,
                                          const std::vector<std::vector<EpisodeRecord>>& records) {
  std::vector<plot::LegendEntry> entries;
  for (size_t i = 0; i < labels.size(); ++i) {
    int ok = 0, n = 0;
    for (const auto& r : records[i])
      if (route_of(suite, r) >= 0) ++n, ok += finished_ok(r);
    const cv::Scalar colour = plot::colour(i);
    entries.push_back({labels[i] + " (" + std::to_string(ok) + "/" + std::to_string(n) + ")", [colour](cv::Mat& m, cv::Point p) {
                         cv::line(m, p + cv::Point(0, 7), p + cv::Point(24, 7), plot::kInk, 5, cv::LINE_AA);
                         cv::line(m, p + cv::Point(0, 7), p + cv::Point(24, 7), colour, 3, cv::LINE_AA);
                       }});
  }
  entries.push_back({"reached the goal", [](cv::Mat& m, cv::Point p) {
                       cv::circle(m, p + cv::Point(12, 7), 6, cv::Scalar(160, 160, 160), cv::FILLED, cv::LINE_AA);
                       cv::circle(m, p + cv::Point(12, 7), 6, plot::kInk, 1, cv::LINE_AA);
                     }});
  entries.push_back({"failed (outcome other than success)", [](cv::Mat& m, cv::Point p) {
                       cv::line(m, p + cv::Point(6, 1), p + cv::Point(18, 13), plot::kInk, 3, cv::LINE_AA);
                       cv::line(m, p + cv::Point(6, 13), p + cv::Point(18, 1), plot::kInk, 3, cv::LINE_AA);
                     }});
  // (a copy, not a structured binding: clang 14, which builds the fuzz targets, cannot capture those)
  for (const auto& key : terrain_map_key(true)) {
    const cv::Scalar colour = key.second;
    entries.push_back({key.first, [colour](cv::Mat& m, cv::Point p) {
                         cv::rectangle(m, p + cv::Point(4, 0), p + cv::Point(20, 14), colour, cv::FILLED);
                         cv::rectangle(m, p + cv::Point(4, 0), p + cv::Point(20, 14), plot::kInk, 1);
                       }});
  }
  return entries;
}

// --- learning curves -------------------------------------------------------------------------

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::stringstream ss(line);
  while (std::getline(ss, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

// Linear interpolation of the finite points of (xs, ys) at x; NaN outside them.
double interpolate(const std::vector<double>& xs, const std::vector<double>& ys, double x) {
  double x_prev = kNan, y_prev = kNan;
  for (size_t k = 0; k < xs.size(); ++k) {
    if (!std::isfinite(ys[k])) continue;
    if (xs[k] >= x) {
      if (xs[k] == x || !std::isfinite(x_prev)) return xs[k] == x ? ys[k] : kNan;
      return y_prev + (ys[k] - y_prev) * (x - x_prev) / (xs[k] - x_prev);
    }
    x_prev = xs[k], y_prev = ys[k];
  }
  return kNan;
}

// The range of x where a seed's series has finite values.
std::pair<double, double> finite_range(const std::vector<double>& xs, const std::vector<double>& ys) {
  double lo = kNan, hi = kNan;
  for (size_t k = 0; k < xs.size(); ++k)
    if (std::isfinite(ys[k])) {
      if (!std::isfinite(lo)) lo = xs[k];
      hi = xs[k];
    }
  return {lo, hi};
}

// The mean of the seeds' series on 200 env steps spanning the range every seed covers (seeds with
// no value at all left out).
plot::Series seed_mean(std::vector<const plot::Series*> seeds) {
  std::erase_if(seeds, [](const plot::Series* s) { return !std::isfinite(finite_range(s->xs, s->ys).first); });
  double lo = -std::numeric_limits<double>::infinity(), hi = -lo;
  for (const plot::Series* s : seeds) {
    const auto [a, b] = finite_range(s->xs, s->ys);
    lo = std::max(lo, a), hi = std::min(hi, b);
  }
  plot::Series mean;
  if (seeds.empty() || !(hi > lo)) return mean;
  const int n = 200;
  for (int k = 0; k < n; ++k) {
    const double x = lo + (hi - lo) * k / (n - 1);
    double sum = 0;
    for (const plot::Series* s : seeds) sum += interpolate(s->xs, s->ys, x);
    mean.xs.push_back(x);
    mean.ys.push_back(sum / static_cast<double>(seeds.size()));
  }
  return mean;
}

}  // namespace

RouteMapFigure render_route_maps(const Suite& suite, const std::vector<std::string>& row_labels,
                                 const std::vector<std::vector<EpisodeRecord>>& records_per_row,
                                 const RouteMapStyle& style) {
  if (suite.routes.empty()) throw InputError("route maps: suite \"" + suite.name + "\" has no routes");
  if (row_labels.size() != records_per_row.size())
    throw InputError("route maps: " + std::to_string(row_labels.size()) + " row labels for " +
                     std::to_string(records_per_row.size()) + " rows of records");
  if (style.columns < 1 || style.panel_pixels < 64 || style.panel_pixels > 4096 || !(style.margin_m >= 0))
    throw InputError("route maps: style needs columns >= 1, panel_pixels in [64, 4096] and margin_m >= 0");
  const int n = static_cast<int>(suite.routes.size());
  const int columns = std::min(style.columns, n), lines = (n + columns - 1) / columns;
  const int cell_w = style.panel_pixels + kPad, cell_h = kCaption + style.panel_pixels + kPad;
  const int width = columns * cell_w + kPad;

  const std::vector<plot::LegendEntry> legend = route_map_legend(suite, row_labels, records_per_row);
  const int legend_h = plot::flow_legend(nullptr, legend, {kPad, kTitle}, width - 2 * kPad);
  const int top = kTitle + legend_h + kPad;
  RouteMapFigure figure;
  figure.image = cv::Mat(top + lines * cell_h, width, CV_8UC3, plot::kWhite);
  plot::put_text(figure.image, "Suite " + suite.name + ": driven paths of " + std::to_string(row_labels.size()) +
                             " row(s) on " + std::to_string(n) + " route(s)",
           {kPad, 24}, 0.65);
  plot::flow_legend(&figure.image, legend, {kPad, kTitle}, width - 2 * kPad);

  // records by route, in row order, so later rows are drawn over earlier ones
  std::vector<std::vector<std::pair<size_t, const EpisodeRecord*>>> by_route(n);
  for (size_t row = 0; row < records_per_row.size(); ++row)
    for (const auto& r : records_per_row[row])
      if (const int k = route_of(suite, r); k >= 0) by_route[k].emplace_back(row, &r);

  for (int k = 0; k < n; ++k) {
    const Route& route = suite.routes[k];
    const MapWindow window = route_window(route, style.margin_m);
    TerrainMapOptions options;
    options.pixels_per_metre = style.panel_pixels / (window.x_max - window.x_min);
    options.window = window;
    options.legend = options.caption = false;
    TerrainMap map = render_terrain_map(generate_terrain(route.terrain), &route, options);
    for (const auto& [row, record] : by_route[k]) draw_trajectory(map.image, map.projection, *record, plot::colour(row));
    plot::draw_scale_bar(map.image, map.projection.pixels_per_metre);

    const cv::Rect area(kPad + (k % columns) * cell_w, top + (k / columns) * cell_h + kCaption, map.image.cols,
                        map.image.rows);
    map.image.copyTo(figure.image(area));
    cv::rectangle(figure.image, area, plot::kInk, 1);
    char caption[160];
    std::snprintf(caption, sizeof caption, "%s  (%.0f m, %s)", route.id.c_str(), route.length(), route.terrain.preset.c_str());
    plot::put_text(figure.image, caption, {area.x, area.y - 6}, 0.5);
    MapProjection in_figure = map.projection;
    in_figure.x_left -= area.x / in_figure.pixels_per_metre;
    in_figure.y_top += area.y / in_figure.pixels_per_metre;
    figure.panels.push_back({route.id, area, in_figure});
  }
  return figure;
}

void write_route_maps(const Suite& suite, const std::vector<std::string>& row_labels,
                      const std::vector<std::vector<EpisodeRecord>>& records_per_row, const fs::path& file,
                      const RouteMapStyle& style) {
  plot::write_png(render_route_maps(suite, row_labels, records_per_row, style).image, file);
}

TrainingCurve read_training_curve(const fs::path& file) {
  const std::string text = read_file(file);
  const std::string name = file.string();
  std::vector<std::string> lines;
  {
    std::stringstream ss(text);
    std::string line;
    while (std::getline(ss, line)) lines.push_back(line.empty() || line.back() != '\r' ? line : line.substr(0, line.size() - 1));
  }
  const bool cut_short = !text.empty() && text.back() != '\n';
  if (lines.empty()) throw InputError(name + ":1: empty file, expected a header line");
  const std::vector<std::string> header = split_csv_line(lines[0]);
  auto column = [&](const char* key) {
    const auto it = std::find(header.begin(), header.end(), key);
    if (it == header.end()) throw InputError(name + ":1: no column \"" + key + "\" in the header");
    return static_cast<size_t>(it - header.begin());
  };
  const size_t steps_col = column("env_steps"), return_col = column("episodic_return"), success_col = column("success_rate");

  TrainingCurve curve;
  for (size_t i = 1; i < lines.size(); ++i) {
    const std::string where = name + ":" + std::to_string(i + 1);
    if (lines[i].empty()) continue;
    const std::vector<std::string> cells = split_csv_line(lines[i]);
    const bool last = i + 1 == lines.size();
    try {
      if (cells.size() != header.size())
        throw InputError(where + ": " + std::to_string(cells.size()) + " cells, the header has " + std::to_string(header.size()));
      auto number = [&](size_t col, bool required) {
        const std::string& cell = cells[col];
        if (cell.empty()) {
          if (required) throw InputError(where + ": empty " + header[col]);
          return kNan;
        }
        size_t used = 0;
        double v = kNan;
        try {
          v = std::stod(cell, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used != cell.size() || !std::isfinite(v))
          throw InputError(where + ": " + header[col] + " \"" + cell + "\" is not a finite number");
        return v;
      };
      const double steps = number(steps_col, true);
      if (!curve.env_steps.empty() && steps < curve.env_steps.back())
        throw InputError(where + ": env_steps " + cells[steps_col] + " is less than the line before's");
      const double ret = number(return_col, false), success = number(success_col, false);
      curve.env_steps.push_back(steps);
      curve.episodic_return.push_back(ret);
      curve.success_rate.push_back(success);
    } catch (const InputError&) {
      if (last && cut_short) break;
      throw;
    }
  }
  return curve;
}

std::vector<MethodCurves> read_learning_curves(const fs::path& baselines_dir) {
  std::vector<MethodCurves> methods;
  std::error_code ec;
  if (!fs::is_directory(baselines_dir, ec)) return methods;
  std::vector<fs::path> method_dirs;
  for (const auto& entry : fs::directory_iterator(baselines_dir, ec))
    if (entry.is_directory(ec)) method_dirs.push_back(entry.path());
  std::sort(method_dirs.begin(), method_dirs.end());
  for (const auto& dir : method_dirs) {
    std::map<int, fs::path> seeds;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      const std::string folder = entry.path().filename().string();
      if (!entry.is_directory(ec) || folder.size() < 5 || folder.rfind("seed", 0) != 0 ||
          !std::all_of(folder.begin() + 4, folder.end(), [](unsigned char c) { return std::isdigit(c); }) ||
          folder.size() > 13)
        continue;
      if (fs::is_regular_file(entry.path() / "training.csv", ec)) seeds[std::stoi(folder.substr(4))] = entry.path() / "training.csv";
    }
    if (seeds.empty()) continue;
    MethodCurves method{dir.filename().string(), {}};
    for (const auto& [seed, file] : seeds) {
      method.seeds.push_back(read_training_curve(file));
      method.seeds.back().seed = seed;
    }
    methods.push_back(std::move(method));
  }
  return methods;
}

cv::Mat render_learning_curves(const std::vector<MethodCurves>& methods, const std::map<std::string, size_t>& colour_of) {
  if (methods.empty()) throw InputError("learning curves: no method to draw");
  const int width = 1400, left = 80, gap = 110, right = 50, bottom = 70, plot_h = 420;
  const int plot_w = (width - left - gap - right) / 2;

  // one colour and legend entry per method; the panels start below the legend, however many lines
  size_t next_colour = 0;
  for (const auto& [method, index] : colour_of) next_colour = std::max(next_colour, index + 1);
  std::vector<cv::Scalar> colours;
  std::vector<plot::LegendEntry> legend;
  for (const auto& m : methods) {
    const auto known = colour_of.find(m.method);
    const cv::Scalar colour = plot::colour(known != colour_of.end() ? known->second : next_colour++);
    colours.push_back(colour);
    const std::string text =
        m.method + " (" + std::to_string(m.seeds.size()) + (m.seeds.size() > 1 ? " seeds, thick: mean)" : " seed)");
    legend.push_back({text, [colour](cv::Mat& img, cv::Point p) { cv::line(img, p + cv::Point(0, 7), p + cv::Point(24, 7), colour, 3, cv::LINE_AA); }});
  }
  const int legend_top = 48;
  const int top = legend_top + plot::flow_legend(nullptr, legend, {left, legend_top}, width - left - right) + 40;
  const int height = top + plot_h + bottom;
  cv::Mat image(height, width, CV_8UC3, plot::kWhite);

  double x_max = 0, r_lo = std::numeric_limits<double>::infinity(), r_hi = -r_lo;
  for (const auto& m : methods)
    for (const auto& s : m.seeds)
      for (size_t k = 0; k < s.env_steps.size(); ++k) {
        x_max = std::max(x_max, s.env_steps[k]);
        if (std::isfinite(s.episodic_return[k])) r_lo = std::min(r_lo, s.episodic_return[k]), r_hi = std::max(r_hi, s.episodic_return[k]);
      }
  if (!(x_max > 0)) x_max = 1;
  // axes end on a tick
  const double x_step = plot::nice_step(x_max, 5);
  x_max = std::ceil(x_max / x_step - 1e-9) * x_step;
  if (!std::isfinite(r_lo)) r_lo = 0, r_hi = 1;
  if (r_hi - r_lo < 1e-9) r_lo -= 0.5, r_hi += 0.5;
  const double pad = 0.05 * (r_hi - r_lo);
  // ticks at round values, so the axis starts and ends on one
  const double r_step = plot::nice_step(r_hi - r_lo + 2 * pad, 5);
  const plot::Axes returns{{left, top, plot_w, plot_h}, x_max, std::floor((r_lo - pad) / r_step) * r_step,
                     std::ceil((r_hi + pad) / r_step) * r_step, x_step, r_step};
  const plot::Axes success{{left + plot_w + gap, top, plot_w, plot_h}, x_max, -0.02, 1.02, x_step, 0.2};
  plot::draw_axes(image, returns, "Episodic return (mean of the last finished episodes)", "environment steps");
  plot::draw_axes(image, success, "Success rate", "environment steps");

  for (size_t i = 0; i < methods.size(); ++i) {
    const MethodCurves& m = methods[i];
    const cv::Scalar colour = colours[i];
    const bool several = m.seeds.size() > 1;
    for (const plot::Axes* axes : {&returns, &success}) {
      std::vector<plot::Series> seeds;
      for (const auto& s : m.seeds) seeds.push_back({s.env_steps, axes == &returns ? s.episodic_return : s.success_rate});
      for (const auto& s : seeds) plot::draw_series(image, *axes, s, several ? plot::lighter(colour, 0.45) : colour, several ? 1 : 3);
      if (several) {
        std::vector<const plot::Series*> pointers;
        for (const auto& s : seeds) pointers.push_back(&s);
        plot::draw_series(image, *axes, seed_mean(pointers), colour, 3);
      }
    }
  }
  plot::put_text(image, "Learning curves of the learned methods (baselines/<folder>/seed<S>/training.csv)", {left, 32}, 0.7);
  plot::flow_legend(&image, legend, {left, legend_top}, width - left - right);
  return image;
}

void write_learning_curves(const fs::path& baselines_dir, const fs::path& file,
                           const std::map<std::string, size_t>& colour_of) {
  const std::vector<MethodCurves> methods = read_learning_curves(baselines_dir);
  if (methods.empty())
    throw InputError(baselines_dir.string() + ": no <method>/seed<S>/training.csv, so no learning curves to draw");
  plot::write_png(render_learning_curves(methods, colour_of), file);
}

}  // namespace offroad
