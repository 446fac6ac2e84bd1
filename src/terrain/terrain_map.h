// The top-down terrain map as an image in memory, with the world->pixel mapping it was drawn with,
// so other pictures (route maps of a table, write_terrain_png) can draw on it or compose it.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "offroad/scenario.h"
#include "offroad/terrain.h"

namespace offroad {

/// World (x east, y north, metres) -> image (column to the right, row down, pixels), north up.
struct MapProjection {
  double x_left = 0.0;            ///< world x of the image's left edge
  double y_top = 0.0;             ///< world y of the image's top edge
  double pixels_per_metre = 1.0;

  /// Sub-pixel image position of a world point (pixel (c, r) covers [c, c+1) x [r, r+1)).
  cv::Point2d pixel(Vec2 world) const {
    return {(world.x - x_left) * pixels_per_metre, (y_top - world.y) * pixels_per_metre};
  }
  /// The same position with `shift` fractional bits, for OpenCV's sub-pixel drawing calls.
  cv::Point fixed_point(Vec2 world, int shift) const;
};

/// A world rectangle, x_min < x_max and y_min < y_max.
struct MapWindow {
  double x_min = 0.0, y_min = 0.0, x_max = 0.0, y_max = 0.0;
};

struct TerrainMapOptions {
  double pixels_per_metre = 3.0;  ///< in (0.05, 20]
  /// The part of the world to draw; none: the heightmap's extent. Parts of the window off the
  /// heightmap are drawn in a neutral grey.
  std::optional<MapWindow> window;
  bool legend = true;             ///< the colour key (terrain_map_key()), top left
  bool caption = true;            ///< the scale bar and "preset seed  z range  route", bottom left
};

/// An 8-bit BGR image and the projection it was drawn with.
struct TerrainMap {
  cv::Mat image;
  MapProjection projection;
};

/// Draws the shaded relief (hillshade over a hypsometric tint, too-steep and ditch cells tinted),
/// the obstacles and, if `route` is given, its reference path, start (with heading) and goal
/// circle. Throws InputError for a scale out of range, an empty window or an image over 64
/// megapixels.
TerrainMap render_terrain_map(const Terrain& terrain, const Route* route, const TerrainMapOptions& options = {});

/// What the map's colours mean, in legend order: the terrain classes and obstacle kinds, then
/// "reference path", "start" and "goal". Colours are BGR.
std::vector<std::pair<std::string, cv::Scalar>> terrain_map_key(bool with_route);

}  // namespace offroad
