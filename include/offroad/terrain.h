// The terrain of a scenario: a regular height grid and the obstacles standing on it.
//
// The world frame is x east, y north, z up; the map is centred on the origin. These types are what a
// controller sees of the map (planners read heights and obstacles; the simulator builds its MuJoCo
// heightfield and obstacle geoms from the same data, so the two never disagree).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "offroad/geometry.h"

namespace offroad {

/// Heights on a regular grid. Sample (ix, iy) is at (x0 + ix * cell, y0 + iy * cell).
struct Heightmap {
  int nx = 0;              ///< samples along x
  int ny = 0;              ///< samples along y
  double cell = 1.0;       ///< grid spacing, metres
  double x0 = 0.0;         ///< x of sample column 0
  double y0 = 0.0;         ///< y of sample row 0
  std::vector<float> z;    ///< heights in metres, row-major: z[iy * nx + ix]

  double x_max() const { return x0 + (nx - 1) * cell; }
  double y_max() const { return y0 + (ny - 1) * cell; }
  float at(int ix, int iy) const { return z[static_cast<size_t>(iy) * nx + ix]; }
  float& at(int ix, int iy) { return z[static_cast<size_t>(iy) * nx + ix]; }
  bool contains(double x, double y) const { return x >= x0 && x <= x_max() && y >= y0 && y <= y_max(); }
  /// Bilinear height at (x, y); points outside the grid are clamped to its edge.
  double height(double x, double y) const;
  /// Gradient (dz/dx, dz/dy) of the bilinear surface at (x, y).
  Vec2 gradient(double x, double y) const;
  /// Slope angle (radians) of the surface at (x, y).
  double slope(double x, double y) const;
  /// Lowest and highest sample.
  float min_height() const;
  float max_height() const;
};

/// A rigid obstacle. Every obstacle blocks the vehicle: none can be driven over.
struct Obstacle {
  enum class Shape { sphere, box, cylinder };
  Shape shape = Shape::sphere;
  std::string kind;        ///< "boulder", "log", "wall", "fence", ...
  double x = 0, y = 0, z = 0;  ///< centre, world frame
  double yaw = 0;          ///< rotation about z, radians
  /// sphere: {radius, -, -}; box: half sizes {along yaw, across, up};
  /// cylinder (a log lying on the ground): {radius, half length along yaw, -}.
  double size[3] = {0, 0, 0};

  /// Signed horizontal distance from (px, py) to the obstacle's footprint (negative inside).
  double footprint_distance(double px, double py) const;
  /// Height of the obstacle's top above z = 0 in the world frame.
  double top() const;
};

/// A generated terrain: the heights, the obstacles, and where they came from.
struct Terrain {
  std::string preset;      ///< preset name, e.g. "hybrid"
  uint64_t seed = 0;       ///< generator seed
  Heightmap heightmap;
  std::vector<Obstacle> obstacles;

  /// Smallest footprint distance from (x, y) to any obstacle (large if there are none).
  double obstacle_distance(double x, double y) const;
};

}  // namespace offroad
