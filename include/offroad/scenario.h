// Routes and suites: what an episode asks the vehicle to do.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "offroad/geometry.h"

namespace offroad {

/// Which terrain a route drives on: a preset from terrains/, its seed and parameter overrides.
struct TerrainSpec {
  std::string preset;
  uint64_t seed = 0;
  nlohmann::json params = nlohmann::json::object();  ///< overrides of the preset's fields
};

/// One test or training route.
struct Route {
  std::string id;                 ///< unique within its suite, e.g. "hybrid-03"
  std::string category;           ///< "slopes", "obstacles", "hybrid" or "train"
  TerrainSpec terrain;
  Pose2 start;                    ///< where the vehicle is placed (on the ground, at rest)
  Vec2 goal;
  double goal_radius = 5.0;       ///< success when the vehicle's centre is this close to the goal
  double time_limit_s = 120.0;
  /// A feasible path from start to goal found by a search over a traversability map; what the
  /// `pid` controller follows and what completion is measured along.
  std::vector<Vec2> reference_path;

  /// Arc length of the reference path.
  double length() const;
};

/// A named list of routes, as stored in scenarios/<name>.json.
struct Suite {
  std::string name;
  std::string category;
  std::vector<Route> routes;
};

}  // namespace offroad
