// Small terrains built directly for the planning tests: flat ground, planar slopes, a corridor, a ditch.
#pragma once

#include <cmath>
#include <functional>
#include <string>

#include "offroad/scenario.h"
#include "offroad/terrain.h"

namespace offroad::testing {

/// A square heightmap of `size` metres centred on the origin with heights z(x, y).
inline Terrain surface(double size, double cell, const std::function<double(double, double)>& z) {
  Terrain t;
  Heightmap& h = t.heightmap;
  h.nx = h.ny = static_cast<int>(size / cell) + 1;
  h.cell = cell;
  h.x0 = h.y0 = -size / 2;
  h.z.resize(static_cast<size_t>(h.nx) * h.ny);
  for (int iy = 0; iy < h.ny; ++iy)
    for (int ix = 0; ix < h.nx; ++ix) h.at(ix, iy) = static_cast<float>(z(h.x0 + ix * cell, h.y0 + iy * cell));
  return t;
}

inline Terrain flat(double size = 120.0) {
  return surface(size, 1.0, [](double, double) { return 0.0; });
}

/// A route from the origin `length` metres straight ahead along heading `yaw`, its reference path
/// the straight line, with the given time limit.
inline Route straight_route(const std::string& id, double length, double time_limit_s, double yaw = 0.0) {
  Route route;
  route.id = id;
  route.start = {0.0, 0.0, yaw};
  route.goal = {length * std::cos(yaw), length * std::sin(yaw)};
  route.time_limit_s = time_limit_s;
  route.reference_path = {route.start.position(), route.goal};
  return route;
}

inline Obstacle boulder(double x, double y, double radius) {
  Obstacle o;
  o.shape = Obstacle::Shape::sphere;
  o.kind = "boulder";
  o.x = x;
  o.y = y;
  o.z = radius * 0.5;
  o.size[0] = radius;
  return o;
}

inline Obstacle wall(double x, double y, double half_length, double yaw) {
  Obstacle o;
  o.shape = Obstacle::Shape::box;
  o.kind = "wall";
  o.x = x;
  o.y = y;
  o.yaw = yaw;
  o.size[0] = half_length;
  o.size[1] = 0.3;
  o.size[2] = 1.0;
  return o;
}

/// A straight corridor along +x, walls at y = +-half_width, one boulder on its centre line at x = 25.
inline Terrain corridor_with_boulder(double half_width = 6.0, double boulder_radius = 1.5) {
  Terrain t = flat(120.0);
  t.obstacles.push_back(wall(20.0, half_width, 35.0, 0.0));
  t.obstacles.push_back(wall(20.0, -half_width, 35.0, 0.0));
  t.obstacles.push_back(boulder(25.0, 0.0, boulder_radius));
  return t;
}

/// Flat ground with a ditch across +x at x = `at`: 1.5 m deep, 3 m wide at the top (flat bottom over
/// the middle metre, straight walls), spanning y in [-half_length, half_length], so it can be driven
/// round at either end.
inline Terrain ditch_across(double at = 20.0, double half_length = 6.0) {
  return surface(120, 0.5, [=](double x, double y) {
    if (std::abs(y) > half_length) return 0.0;
    const double d = std::abs(x - at);
    return d <= 0.5 ? -1.5 : d >= 1.5 ? 0.0 : -1.5 * (1.5 - d);
  });
}

}  // namespace offroad::testing
