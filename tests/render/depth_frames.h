// Onboard-camera poses on the bundled suites' terrains, for comparing the ray-cast depth frame with
// the OSMesa one (tests/render/depth_raycast_test.cc, bench/render_bench.cc).
#pragma once

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "core/random.h"
#include "offroad/observation.h"
#include "scenario/suite.h"
#include "sim/world.h"
#include "terrain/generator.h"

namespace offroad::test {

/// Places the chassis at (x, y), `clearance` metres above the terrain there, heading `yaw` with
/// `roll` and `pitch` (radians), at rest, and recomputes the kinematics the cameras read.
inline void place_vehicle(World& world, double x, double y, double yaw, double roll, double pitch,
                          double clearance = 0.45) {
  const mjModel* m = world.model();
  mjData* d = world.data();
  const int joint = mj_name2id(m, mjOBJ_JOINT, "chassis_free");
  mjtNum* q = d->qpos + m->jnt_qposadr[joint];
  q[0] = x;
  q[1] = y;
  q[2] = world.terrain().heightmap.height(x, y) + clearance;
  const double cy = std::cos(0.5 * yaw), sy = std::sin(0.5 * yaw), cp = std::cos(0.5 * pitch),
               sp = std::sin(0.5 * pitch), cr = std::cos(0.5 * roll), sr = std::sin(0.5 * roll);
  q[3] = cr * cp * cy + sr * sp * sy;
  q[4] = sr * cp * cy - cr * sp * sy;
  q[5] = cr * sp * cy + sr * cp * sy;
  q[6] = cr * cp * sy - sr * sp * cy;
  mj_forward(m, d);
}

/// A World on one route of a bundled suite, and where its reference path goes.
struct RouteWorld {
  std::unique_ptr<World> world;
  Route route;
};

inline RouteWorld route_world(const std::string& suite, int index) {
  const Suite s = load_suite(suite);
  const Route& route = s.routes.at(static_cast<size_t>(index));
  auto terrain = std::make_shared<const Terrain>(generate_terrain(route.terrain));
  return {std::make_unique<World>(route, terrain), route};
}

/// Moves the vehicle to the `k`-th of a seeded set of poses: mostly on the reference path, heading
/// along it give or take 35 degrees, rolled and pitched a little; every fourth pose a few metres
/// from an obstacle, looking at it (when the terrain has obstacles); every eighth pitched up to
/// look at the horizon.
inline void pose_vehicle(RouteWorld& rw, uint64_t seed, int k) {
  Rng rng(derive_seed(seed, {static_cast<uint64_t>(k)}));
  const auto& path = rw.route.reference_path;
  const auto& obstacles = rw.world->terrain().obstacles;
  const double roll = rng.uniform(-0.12, 0.12), pitch = rng.uniform(-0.12, 0.12);
  if (k % 4 == 3 && !obstacles.empty()) {
    const Obstacle& o = obstacles[rng.below(obstacles.size())];
    const double bearing = rng.uniform(0, 2 * M_PI), distance = rng.uniform(4.0, 12.0);
    const Heightmap& h = rw.world->terrain().heightmap;
    const double x = std::clamp(o.x + distance * std::cos(bearing), h.x0 + 5, h.x_max() - 5);
    const double y = std::clamp(o.y + distance * std::sin(bearing), h.y0 + 5, h.y_max() - 5);
    place_vehicle(*rw.world, x, y, std::atan2(o.y - y, o.x - x) + rng.uniform(-0.3, 0.3), roll, pitch);
    return;
  }
  const size_t i = rng.below(path.size() - 1);
  const double a = rng.uniform();
  const double x = path[i].x + a * (path[i + 1].x - path[i].x), y = path[i].y + a * (path[i + 1].y - path[i].y);
  const double heading = std::atan2(path[i + 1].y - path[i].y, path[i + 1].x - path[i].x);
  place_vehicle(*rw.world, x, y, heading + rng.uniform(-0.6, 0.6), roll, k % 8 == 7 ? -0.3 : pitch);
}

/// How far a depth frame is from a reference frame of the same size.
struct DepthDifference {
  size_t pixels = 0;
  double median_abs = 0;         ///< metres
  double p99_abs = 0;            ///< metres
  double p99_relative = 0;       ///< |a - b| / b
  double far_relative = 0;       ///< share of pixels with |a - b| > 2% of b + 2 cm: edge pixels
  double mean_observed = 0;      ///< mean |a - b| / 30 m with both clamped to 30 m (the student's input)
};

/// Compares `frames` with `references`, pixel by pixel.
inline DepthDifference depth_difference(const std::vector<Image>& frames, const std::vector<Image>& references) {
  std::vector<double> abs_diff, rel_diff;
  DepthDifference out;
  size_t off = 0;
  for (size_t f = 0; f < frames.size(); ++f) {
    const auto& a = frames[f].data;
    const auto& b = references[f].data;
    for (size_t i = 0; i < a.size() && i < b.size(); ++i) {
      const double d = std::abs(static_cast<double>(a[i]) - b[i]);
      abs_diff.push_back(d);
      rel_diff.push_back(d / std::max(static_cast<double>(b[i]), 1e-3));
      if (d > 0.02 * b[i] + 0.02) ++off;
      const double ca = std::min(static_cast<double>(a[i]), 30.0), cb = std::min(static_cast<double>(b[i]), 30.0);
      out.mean_observed += std::abs(ca - cb) / 30.0;
    }
  }
  out.pixels = abs_diff.size();
  if (out.pixels == 0) return out;
  out.mean_observed /= static_cast<double>(out.pixels);
  auto quantile = [](std::vector<double> v, double q) {
    const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    return v[k];
  };
  out.median_abs = quantile(abs_diff, 0.5);
  out.p99_abs = quantile(abs_diff, 0.99);
  out.p99_relative = quantile(rel_diff, 0.99);
  out.far_relative = static_cast<double>(off) / static_cast<double>(out.pixels);
  return out;
}

}  // namespace offroad::test
