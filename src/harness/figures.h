// The pictures of a comparison table: per suite, a map of every route with each row's driven path
// (OUT/routes_<suite>.png), and the learned methods' learning curves (OUT/learning_curves.png). They
// are drawn with the primitives of harness/plot.h.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "harness/episode.h"
#include "offroad/scenario.h"
#include "terrain/terrain_map.h"

namespace offroad {

struct RouteMapStyle {
  int columns = 4;            ///< panels per line
  int panel_pixels = 360;     ///< side of each route's square panel
  double margin_m = 20.0;     ///< terrain shown around the route's bounding box
};

/// One route's panel in a route-map figure.
struct RouteMapPanel {
  std::string route;          ///< route id
  cv::Rect area;              ///< where the panel sits in the figure
  MapProjection projection;   ///< world -> figure pixel (not panel pixel)
};

struct RouteMapFigure {
  cv::Mat image;              ///< 8-bit BGR
  std::vector<RouteMapPanel> panels;  ///< in suite order
};

/// Draws a suite's routes in a grid of square panels, min(columns, routes) wide: each the route's
/// terrain map (terrain_map.h) around the bounding box of its reference path, start and goal (plus
/// margin_m), with every record's trajectory as a polyline in its row's colour (plot::colour(row)),
/// ending in a filled dot (success) or an X (any other outcome), captioned with the route id. The
/// figure is min(columns, routes) * (panel_pixels + 12) + 12 pixels wide; above the panels are a
/// title and a legend (row colours with their success counts, the route and terrain key).
/// `records_per_row[i]` are row i's records, matched to routes by route_index and route id; records
/// of routes not in the suite are ignored, routes without records are drawn without paths. Throws
/// InputError for an empty suite, mismatched row counts or a bad style.
RouteMapFigure render_route_maps(const Suite& suite, const std::vector<std::string>& row_labels,
                                 const std::vector<std::vector<EpisodeRecord>>& records_per_row,
                                 const RouteMapStyle& style = {});

/// render_route_maps written atomically as a PNG to `file` (parent folders created).
void write_route_maps(const Suite& suite, const std::vector<std::string>& row_labels,
                      const std::vector<std::vector<EpisodeRecord>>& records_per_row, const std::filesystem::path& file,
                      const RouteMapStyle& style = {});

/// One seed's training curve from its training.csv. Return and success rate are NaN where no
/// episode had finished yet (the empty cells).
struct TrainingCurve {
  int seed = 0;
  std::vector<double> env_steps;
  std::vector<double> episodic_return;
  std::vector<double> success_rate;
};

/// Reads the env_steps, episodic_return and success_rate columns of a training.csv (the format of
/// learning/training_log.h; columns found by header name). A last line without its newline is a
/// write cut short (a training run still writing) and is dropped. Throws InputError naming the file
/// and line for a missing column, a wrong cell count, a cell that is not a number, or env_steps
/// that decrease.
TrainingCurve read_training_curve(const std::filesystem::path& file);

/// A learned method's seeds.
struct MethodCurves {
  std::string method;                 ///< the folder name under baselines/
  std::vector<TrainingCurve> seeds;   ///< by seed number
};

/// Every baselines_dir/<method>/seed<S>/training.csv, methods sorted by name. Throws InputError as
/// read_training_curve does.
std::vector<MethodCurves> read_learning_curves(const std::filesystem::path& baselines_dir);

/// Two panels, episodic return and success rate against environment steps: one colour per method,
/// each seed thin and, with several seeds, their mean on a common env-step grid (where every seed
/// has data) thick (a single seed is drawn thick); the legend says each method's seed count.
/// `colour_of` gives a method its plot::colour index (its row in a table, so that a method has the
/// same colour on the route maps); the other methods take the next unused indices. Throws
/// InputError when `methods` is empty.
cv::Mat render_learning_curves(const std::vector<MethodCurves>& methods,
                               const std::map<std::string, size_t>& colour_of = {});

/// read_learning_curves + render_learning_curves, written atomically as a PNG to `file`. Throws
/// InputError when no method has a training.csv.
void write_learning_curves(const std::filesystem::path& baselines_dir, const std::filesystem::path& file,
                           const std::map<std::string, size_t>& colour_of = {});

}  // namespace offroad
