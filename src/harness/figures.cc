#include "harness/figures.h"

#include <algorithm>
#include <cmath>
#include <cctype>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/paths.h"
#include "offroad/error.h"
#include "terrain/generator.h"

namespace offroad {

namespace {

namespace fs = std::filesystem;

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
const cv::Scalar kInk(30, 30, 30), kWhite(255, 255, 255), kGridLine(225, 225, 225);
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

void write_png(const cv::Mat& image, const fs::path& file) {
  std::vector<uchar> png;
  if (!cv::imencode(".png", image, png)) throw InputError(file.string() + ": cannot encode PNG");
  write_file_atomic(file, std::string(png.begin(), png.end()));
}

int text_width(const std::string& text, double scale) {
  int baseline = 0;
  return cv::getTextSize(text, kFont, scale, 1, &baseline).width;
}

void put_text(cv::Mat& image, const std::string& text, cv::Point at, double scale, const cv::Scalar& colour = kInk) {
  cv::putText(image, text, at, kFont, scale, colour, 1, cv::LINE_AA);
}

// A round number near range / target_count, for axis ticks and scale bars: 1, 2 or 5 times a power of ten.
double nice_step(double range, double target_count) {
  const double raw = range / target_count;
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0})
    if (m * power >= raw) return m * power;
  return 10 * power;
}

// "0", "500", "250k", "1.5M": tick labels that stay short for environment-step counts.
std::string tick_label(double v, double step) {
  char text[64];
  const double a = std::abs(v);
  if (a >= 1e6 && step >= 1e5)
    std::snprintf(text, sizeof text, "%gM", std::round(v / 1e5) / 10);
  else if (a >= 1e3 && step >= 1e2)
    std::snprintf(text, sizeof text, "%gk", std::round(v / 1e2) / 10);
  else
    std::snprintf(text, sizeof text, "%g", std::round(v / step * 1e3) / 1e3 * step);
  return text;
}

// --- route maps ------------------------------------------------------------------------------

constexpr int kPad = 12, kCaption = 22, kTitle = 34, kLegendLine = 22;
constexpr double kLegendScale = 0.45;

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
  cv::polylines(image, line, false, kInk, 5, cv::LINE_AA, shift);
  cv::polylines(image, line, false, colour, 3, cv::LINE_AA, shift);
  const cv::Point end = line.back();
  if (finished_ok(record)) {
    cv::circle(image, end, 6 << shift, colour, cv::FILLED, cv::LINE_AA, shift);
    cv::circle(image, end, 6 << shift, kInk, 1, cv::LINE_AA, shift);
  } else {
    const int d = 6 << shift;
    for (int pass = 0; pass < 2; ++pass) {
      const cv::Scalar& c = pass == 0 ? kInk : colour;
      const int thick = pass == 0 ? 5 : 3;
      cv::line(image, end + cv::Point(-d, -d), end + cv::Point(d, d), c, thick, cv::LINE_AA, shift);
      cv::line(image, end + cv::Point(-d, d), end + cv::Point(d, -d), c, thick, cv::LINE_AA, shift);
    }
  }
}

// A scale bar of the largest round length up to a quarter of the panel, bottom left.
void draw_scale_bar(cv::Mat& panel, double pixels_per_metre) {
  const double quarter = panel.cols / pixels_per_metre / 4, power = std::pow(10.0, std::floor(std::log10(quarter)));
  double bar = power;
  for (double m : {2.0, 5.0})
    if (m * power <= quarter) bar = m * power;
  const int bar_px = static_cast<int>(std::lround(bar * pixels_per_metre));
  const std::string text = tick_label(bar, bar) + " m";
  const int x0 = 8, y0 = panel.rows - 10;
  cv::rectangle(panel, {x0 - 4, y0 - 20}, {x0 + bar_px + text_width(text, 0.4) + 12, y0 + 5}, kWhite, cv::FILLED);
  cv::rectangle(panel, {x0, y0 - 5}, {x0 + bar_px, y0}, kInk, cv::FILLED);
  cv::rectangle(panel, {x0 + bar_px / 2, y0 - 5}, {x0 + bar_px, y0}, kWhite, cv::FILLED);
  cv::rectangle(panel, {x0, y0 - 5}, {x0 + bar_px, y0}, kInk, 1);
  put_text(panel, text, {x0 + bar_px + 6, y0}, 0.4);
}

// Legend entries flowed into lines no wider than `width`; each entry is a swatch drawn by `swatch`
// and its text. Returns the height used; draws only when `image` is not null.
struct LegendEntry {
  std::string text;
  std::function<void(cv::Mat&, cv::Point)> swatch;  // draws into a 24 x 14 box at the point
};

int flow_legend(cv::Mat* image, const std::vector<LegendEntry>& entries, cv::Point origin, int width) {
  int x = origin.x, y = origin.y;
  for (const auto& e : entries) {
    const int w = 30 + text_width(e.text, kLegendScale) + 20;
    if (x > origin.x && x + w > origin.x + width) x = origin.x, y += kLegendLine;
    if (image) {
      e.swatch(*image, {x, y + 4});
      put_text(*image, e.text, {x + 30, y + 15}, kLegendScale);
    }
    x += w;
  }
  return y + kLegendLine - origin.y;
}

std::vector<LegendEntry> route_map_legend(const Suite& suite, const std::vector<std::string>& labels,
                                          const std::vector<std::vector<EpisodeRecord>>& records) {
  std::vector<LegendEntry> entries;
  for (size_t i = 0; i < labels.size(); ++i) {
    int ok = 0, n = 0;
    for (const auto& r : records[i])
      if (route_of(suite, r) >= 0) ++n, ok += finished_ok(r);
    const cv::Scalar colour = figure_colour(i);
    entries.push_back({labels[i] + " (" + std::to_string(ok) + "/" + std::to_string(n) + ")", [colour](cv::Mat& m, cv::Point p) {
                         cv::line(m, p + cv::Point(0, 7), p + cv::Point(24, 7), kInk, 5, cv::LINE_AA);
                         cv::line(m, p + cv::Point(0, 7), p + cv::Point(24, 7), colour, 3, cv::LINE_AA);
                       }});
  }
  entries.push_back({"reached the goal", [](cv::Mat& m, cv::Point p) {
                       cv::circle(m, p + cv::Point(12, 7), 6, cv::Scalar(160, 160, 160), cv::FILLED, cv::LINE_AA);
                       cv::circle(m, p + cv::Point(12, 7), 6, kInk, 1, cv::LINE_AA);
                     }});
  entries.push_back({"failed (outcome other than success)", [](cv::Mat& m, cv::Point p) {
                       cv::line(m, p + cv::Point(6, 1), p + cv::Point(18, 13), kInk, 3, cv::LINE_AA);
                       cv::line(m, p + cv::Point(6, 13), p + cv::Point(18, 1), kInk, 3, cv::LINE_AA);
                     }});
  // (a copy, not a structured binding: clang 14, which builds the fuzz targets, cannot capture those)
  for (const auto& key : terrain_map_key(true)) {
    const cv::Scalar colour = key.second;
    entries.push_back({key.first, [colour](cv::Mat& m, cv::Point p) {
                         cv::rectangle(m, p + cv::Point(4, 0), p + cv::Point(20, 14), colour, cv::FILLED);
                         cv::rectangle(m, p + cv::Point(4, 0), p + cv::Point(20, 14), kInk, 1);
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

struct Series {
  std::vector<double> xs, ys;
};

// The mean of the seeds' series on 200 env steps spanning the range every seed covers (seeds with
// no value at all left out).
Series seed_mean(std::vector<const Series*> seeds) {
  std::erase_if(seeds, [](const Series* s) { return !std::isfinite(finite_range(s->xs, s->ys).first); });
  double lo = -std::numeric_limits<double>::infinity(), hi = -lo;
  for (const Series* s : seeds) {
    const auto [a, b] = finite_range(s->xs, s->ys);
    lo = std::max(lo, a), hi = std::min(hi, b);
  }
  Series mean;
  if (seeds.empty() || !(hi > lo)) return mean;
  const int n = 200;
  for (int k = 0; k < n; ++k) {
    const double x = lo + (hi - lo) * k / (n - 1);
    double sum = 0;
    for (const Series* s : seeds) sum += interpolate(s->xs, s->ys, x);
    mean.xs.push_back(x);
    mean.ys.push_back(sum / static_cast<double>(seeds.size()));
  }
  return mean;
}

cv::Scalar lighter(const cv::Scalar& c, double amount) { return c * (1 - amount) + kWhite * amount; }

struct Axes {
  cv::Rect plot;
  double x_max = 1, y_lo = 0, y_hi = 1;
  double x_step = 1, y_step = 1;  ///< tick spacing
  cv::Point2d at(double x, double y) const {
    return {plot.x + plot.width * x / x_max, plot.y + plot.height * (1 - (y - y_lo) / (y_hi - y_lo))};
  }
};

void draw_axes(cv::Mat& image, const Axes& axes, const std::string& title, const std::string& x_label) {
  const cv::Rect& r = axes.plot;
  const double x_step = axes.x_step, y_step = axes.y_step;
  for (double x = 0; x <= axes.x_max * (1 + 1e-9); x += x_step) {
    const int px = static_cast<int>(std::lround(axes.at(x, axes.y_lo).x));
    cv::line(image, {px, r.y}, {px, r.y + r.height}, kGridLine, 1);
    cv::line(image, {px, r.y + r.height}, {px, r.y + r.height + 5}, kInk, 1);
    const std::string text = tick_label(x, x_step);
    put_text(image, text, {px - text_width(text, 0.42) / 2, r.y + r.height + 20}, 0.42);
  }
  for (double y = std::ceil(axes.y_lo / y_step) * y_step; y <= axes.y_hi + 1e-9 * y_step; y += y_step) {
    const int py = static_cast<int>(std::lround(axes.at(0, y).y));
    cv::line(image, {r.x, py}, {r.x + r.width, py}, kGridLine, 1);
    cv::line(image, {r.x - 5, py}, {r.x, py}, kInk, 1);
    const std::string text = tick_label(std::abs(y) < 1e-9 * y_step ? 0.0 : y, y_step);
    put_text(image, text, {r.x - 9 - text_width(text, 0.42), py + 5}, 0.42);
  }
  cv::rectangle(image, r, kInk, 1);
  put_text(image, title, {r.x, r.y - 12}, 0.6);
  put_text(image, x_label, {r.x + r.width / 2 - text_width(x_label, 0.5) / 2, r.y + r.height + 42}, 0.5);
}

// Polylines through the finite points, broken where a value is missing, clipped to the plot.
void draw_series(cv::Mat& image, const Axes& axes, const Series& s, const cv::Scalar& colour, int thickness) {
  cv::Mat plot = image(axes.plot);
  const int shift = 4;
  std::vector<cv::Point> run;
  auto flush = [&] {
    if (run.size() > 1) cv::polylines(plot, run, false, colour, thickness, cv::LINE_AA, shift);
    if (run.size() == 1) cv::circle(plot, run[0], thickness << shift, colour, cv::FILLED, cv::LINE_AA, shift);
    run.clear();
  };
  for (size_t k = 0; k < s.xs.size(); ++k) {
    if (!std::isfinite(s.ys[k])) {
      flush();
      continue;
    }
    const cv::Point2d p = axes.at(s.xs[k], s.ys[k]) - cv::Point2d(axes.plot.x, axes.plot.y);
    run.emplace_back(static_cast<int>(std::lround(p.x * (1 << shift))), static_cast<int>(std::lround(p.y * (1 << shift))));
  }
  flush();
}

}  // namespace

cv::Scalar figure_colour(size_t index) {
  // RGB, apart from each other and visible on white and on the terrain tint; the red that is close
  // to the map's goal comes late. 24 colours: a table of the paper's rows and the ablations (21)
  // never repeats one.
  static const int palette[][3] = {{31, 119, 180}, {255, 127, 14}, {44, 160, 44},   {148, 103, 189},
                                   {23, 190, 207}, {227, 119, 194}, {140, 86, 75},  {188, 189, 34},
                                   {0, 0, 128},    {0, 0, 0},      {0, 128, 128},   {214, 39, 40},
                                   {128, 0, 0},    {255, 0, 255},  {127, 127, 127}, {100, 100, 255},
                                   {0, 200, 90},   {255, 200, 0},  {120, 60, 0},    {90, 0, 160},
                                   {255, 120, 120}, {0, 90, 40},   {160, 200, 255}, {200, 0, 120}};
  constexpr size_t n = sizeof palette / sizeof palette[0];
  if (index < n) return cv::Scalar(palette[index][2], palette[index][1], palette[index][0]);
  // beyond the palette: hues a golden angle apart, never repeating a neighbour (starting off red)
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(std::fmod(40.0 + (index - n) * 137.508, 360.0) / 2, 200, 230)), bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
  return cv::Scalar(c[0], c[1], c[2]);
}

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

  const std::vector<LegendEntry> legend = route_map_legend(suite, row_labels, records_per_row);
  const int legend_h = flow_legend(nullptr, legend, {kPad, kTitle}, width - 2 * kPad);
  const int top = kTitle + legend_h + kPad;
  RouteMapFigure figure;
  figure.image = cv::Mat(top + lines * cell_h, width, CV_8UC3, kWhite);
  put_text(figure.image, "Suite " + suite.name + ": driven paths of " + std::to_string(row_labels.size()) +
                             " row(s) on " + std::to_string(n) + " route(s)",
           {kPad, 24}, 0.65);
  flow_legend(&figure.image, legend, {kPad, kTitle}, width - 2 * kPad);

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
    for (const auto& [row, record] : by_route[k]) draw_trajectory(map.image, map.projection, *record, figure_colour(row));
    draw_scale_bar(map.image, map.projection.pixels_per_metre);

    const cv::Rect area(kPad + (k % columns) * cell_w, top + (k / columns) * cell_h + kCaption, map.image.cols,
                        map.image.rows);
    map.image.copyTo(figure.image(area));
    cv::rectangle(figure.image, area, kInk, 1);
    char caption[160];
    std::snprintf(caption, sizeof caption, "%s  (%.0f m, %s)", route.id.c_str(), route.length(), route.terrain.preset.c_str());
    put_text(figure.image, caption, {area.x, area.y - 6}, 0.5);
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
  write_png(render_route_maps(suite, row_labels, records_per_row, style).image, file);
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
  std::vector<LegendEntry> legend;
  for (const auto& m : methods) {
    const auto known = colour_of.find(m.method);
    const cv::Scalar colour = figure_colour(known != colour_of.end() ? known->second : next_colour++);
    colours.push_back(colour);
    const std::string text =
        m.method + " (" + std::to_string(m.seeds.size()) + (m.seeds.size() > 1 ? " seeds, thick: mean)" : " seed)");
    legend.push_back({text, [colour](cv::Mat& img, cv::Point p) { cv::line(img, p + cv::Point(0, 7), p + cv::Point(24, 7), colour, 3, cv::LINE_AA); }});
  }
  const int legend_top = 48;
  const int top = legend_top + flow_legend(nullptr, legend, {left, legend_top}, width - left - right) + 40;
  const int height = top + plot_h + bottom;
  cv::Mat image(height, width, CV_8UC3, kWhite);

  double x_max = 0, r_lo = std::numeric_limits<double>::infinity(), r_hi = -r_lo;
  for (const auto& m : methods)
    for (const auto& s : m.seeds)
      for (size_t k = 0; k < s.env_steps.size(); ++k) {
        x_max = std::max(x_max, s.env_steps[k]);
        if (std::isfinite(s.episodic_return[k])) r_lo = std::min(r_lo, s.episodic_return[k]), r_hi = std::max(r_hi, s.episodic_return[k]);
      }
  if (!(x_max > 0)) x_max = 1;
  // axes end on a tick
  const double x_step = nice_step(x_max, 5);
  x_max = std::ceil(x_max / x_step - 1e-9) * x_step;
  if (!std::isfinite(r_lo)) r_lo = 0, r_hi = 1;
  if (r_hi - r_lo < 1e-9) r_lo -= 0.5, r_hi += 0.5;
  const double pad = 0.05 * (r_hi - r_lo);
  // ticks at round values, so the axis starts and ends on one
  const double r_step = nice_step(r_hi - r_lo + 2 * pad, 5);
  const Axes returns{{left, top, plot_w, plot_h}, x_max, std::floor((r_lo - pad) / r_step) * r_step,
                     std::ceil((r_hi + pad) / r_step) * r_step, x_step, r_step};
  const Axes success{{left + plot_w + gap, top, plot_w, plot_h}, x_max, -0.02, 1.02, x_step, 0.2};
  draw_axes(image, returns, "Episodic return (mean of the last finished episodes)", "environment steps");
  draw_axes(image, success, "Success rate", "environment steps");

  for (size_t i = 0; i < methods.size(); ++i) {
    const MethodCurves& m = methods[i];
    const cv::Scalar colour = colours[i];
    const bool several = m.seeds.size() > 1;
    for (const Axes* axes : {&returns, &success}) {
      std::vector<Series> seeds;
      for (const auto& s : m.seeds) seeds.push_back({s.env_steps, axes == &returns ? s.episodic_return : s.success_rate});
      for (const auto& s : seeds) draw_series(image, *axes, s, several ? lighter(colour, 0.45) : colour, several ? 1 : 3);
      if (several) {
        std::vector<const Series*> pointers;
        for (const auto& s : seeds) pointers.push_back(&s);
        draw_series(image, *axes, seed_mean(pointers), colour, 3);
      }
    }
  }
  put_text(image, "Learning curves of the learned methods (baselines/<folder>/seed<S>/training.csv)", {left, 32}, 0.7);
  flow_legend(&image, legend, {left, legend_top}, width - left - right);
  return image;
}

void write_learning_curves(const fs::path& baselines_dir, const fs::path& file,
                           const std::map<std::string, size_t>& colour_of) {
  const std::vector<MethodCurves> methods = read_learning_curves(baselines_dir);
  if (methods.empty())
    throw InputError(baselines_dir.string() + ": no <method>/seed<S>/training.csv, so no learning curves to draw");
  write_png(render_learning_curves(methods, colour_of), file);
}

}  // namespace offroad
