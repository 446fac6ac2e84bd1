// Methods of the public terrain and scenario types (include/offroad/terrain.h, scenario.h).
#include <algorithm>
#include <cmath>
#include <limits>

#include "offroad/scenario.h"
#include "offroad/terrain.h"

namespace offroad {

namespace {
struct Cell {
  int ix, iy;
  double fx, fy;
};
Cell locate(const Heightmap& h, double x, double y) {
  const double gx = std::clamp((x - h.x0) / h.cell, 0.0, static_cast<double>(h.nx - 1));
  const double gy = std::clamp((y - h.y0) / h.cell, 0.0, static_cast<double>(h.ny - 1));
  int ix = std::min(static_cast<int>(gx), h.nx - 2);
  int iy = std::min(static_cast<int>(gy), h.ny - 2);
  return {ix, iy, gx - ix, gy - iy};
}
}  // namespace

double Heightmap::height(double x, double y) const {
  const Cell c = locate(*this, x, y);
  const double z00 = at(c.ix, c.iy), z10 = at(c.ix + 1, c.iy);
  const double z01 = at(c.ix, c.iy + 1), z11 = at(c.ix + 1, c.iy + 1);
  return (1 - c.fy) * ((1 - c.fx) * z00 + c.fx * z10) + c.fy * ((1 - c.fx) * z01 + c.fx * z11);
}

Vec2 Heightmap::gradient(double x, double y) const {
  const Cell c = locate(*this, x, y);
  const double z00 = at(c.ix, c.iy), z10 = at(c.ix + 1, c.iy);
  const double z01 = at(c.ix, c.iy + 1), z11 = at(c.ix + 1, c.iy + 1);
  const double dzdx = ((1 - c.fy) * (z10 - z00) + c.fy * (z11 - z01)) / cell;
  const double dzdy = ((1 - c.fx) * (z01 - z00) + c.fx * (z11 - z10)) / cell;
  return {dzdx, dzdy};
}

double Heightmap::slope(double x, double y) const { return std::atan(gradient(x, y).norm()); }

float Heightmap::min_height() const { return z.empty() ? 0.f : *std::min_element(z.begin(), z.end()); }
float Heightmap::max_height() const { return z.empty() ? 0.f : *std::max_element(z.begin(), z.end()); }

double Obstacle::footprint_distance(double px, double py) const {
  const double dx = px - x, dy = py - y;
  switch (shape) {
    case Shape::sphere:
      return std::hypot(dx, dy) - size[0];
    case Shape::box:
    case Shape::cylinder: {
      const double c = std::cos(yaw), s = std::sin(yaw);
      const double lx = c * dx + s * dy, ly = -s * dx + c * dy;
      // box: half sizes (size[0] along yaw, size[1] across); a lying cylinder: half length size[1]
      // along yaw and radius size[0] across.
      const double ax = shape == Shape::box ? size[0] : size[1];
      const double ay = shape == Shape::box ? size[1] : size[0];
      const double qx = std::abs(lx) - ax, qy = std::abs(ly) - ay;
      const double outside = std::hypot(std::max(qx, 0.0), std::max(qy, 0.0));
      return outside + std::min(std::max(qx, qy), 0.0);
    }
  }
  return std::numeric_limits<double>::infinity();
}

double Obstacle::top() const {
  switch (shape) {
    case Shape::sphere:
    case Shape::cylinder:
      return z + size[0];
    case Shape::box:
      return z + size[2];
  }
  return z;
}

double Terrain::obstacle_distance(double x, double y) const {
  double d = std::numeric_limits<double>::infinity();
  for (const auto& o : obstacles) d = std::min(d, o.footprint_distance(x, y));
  return d;
}

double Route::length() const {
  double s = 0.0;
  for (size_t i = 1; i < reference_path.size(); ++i) s += (reference_path[i] - reference_path[i - 1]).norm();
  return s;
}

}  // namespace offroad
