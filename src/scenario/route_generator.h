// Seeded routes on a terrain: a start and goal, and a smooth feasible reference path between them
// (A* over the traversability grid, shortcut, then relaxed into curves the vehicle can follow).
#pragma once

#include <optional>
#include <vector>

#include "core/random.h"
#include "offroad/scenario.h"
#include "offroad/terrain.h"
#include "terrain/traversability.h"

namespace offroad {

/// What the straight start->goal segment of a route must run into, so that a route cannot be
/// driven by aiming at the goal.
enum class RouteChallenge {
  none,
  obstacles,  ///< passes within `obstacle_block_distance_m` of an obstacle footprint or through a ditch
  slopes,     ///< crosses at least `min_steep_length_m` of terrain beyond the grade / side-slope limits
  any,        ///< either of the two
};

/// Parameters of route generation (the suites' values come from scenarios/generator.json).
struct RouteOptions {
  double min_length_m = 150.0;   ///< reference path length range
  double max_length_m = 400.0;
  double goal_radius_m = 5.0;
  double time_base_s = 30.0;     ///< time limit = base + length / speed, rounded up to a second
  double time_speed_mps = 3.0;
  double path_spacing_m = 2.0;   ///< reference path points are at most this far apart
  double map_margin_m = 15.0;    ///< start and goal keep this far from the map edge
  double min_turn_radius_m = 8.0;    ///< the reference path never curves tighter than this
  double smooth_turn_radius_m = 12.0;  ///< smoothing stops once the path is this gentle everywhere
  RouteChallenge challenge = RouteChallenge::none;
  double obstacle_block_distance_m = 1.0;
  double min_steep_length_m = 6.0;
  int max_attempts = 60;         ///< start/goal pairs tried before random_route gives up
  TraversabilityOptions traversability;
};

/// The nominal traversability map of a terrain and a stricter one (more clearance, gentler limits)
/// that the path shortcutting uses, so smoothing has room to round corners.
class RoutePlanner {
 public:
  RoutePlanner(const Terrain& terrain, const RouteOptions& options);
  const TraversabilityMap& map() const { return nominal_; }
  const RouteOptions& options() const { return options_; }

  /// A smooth feasible path from start to goal (points <= path_spacing_m apart, rounded to 1 cm),
  /// or nullopt if the search finds none or smoothing cannot make it gentle enough.
  std::optional<std::vector<Vec2>> plan(Vec2 start, Vec2 goal) const;
  /// The raw A* grid path (sample positions), or empty if start and goal are not connected.
  std::vector<Vec2> grid_path(Vec2 start, Vec2 goal) const;

 private:
  std::vector<Vec2> shortcut(const std::vector<Vec2>& path) const;
  std::optional<std::vector<Vec2>> smooth(const std::vector<Vec2>& path) const;

  const Terrain* terrain_;
  RouteOptions options_;
  TraversabilityMap nominal_;
  TraversabilityMap strict_;
  std::vector<unsigned char> open_;  // A* may visit the sample
};

/// Whether the segment a -> b passes within `distance_m` of an obstacle footprint or through a ditch.
bool segment_hits_obstacle(const TraversabilityMap& map, Vec2 a, Vec2 b, double distance_m);
/// How many metres of the segment a -> b exceed the grade or side-slope limit for travel along it.
double segment_steep_length(const TraversabilityMap& map, Vec2 a, Vec2 b);
/// Whether the straight segment of a start/goal pair meets the challenge.
bool meets_challenge(const TraversabilityMap& map, Vec2 start, Vec2 goal, const RouteOptions& options);

/// Smallest radius of curvature along a path, from circles through points about 4 m apart.
double min_turn_radius(const std::vector<Vec2>& path);

/// A random route on the terrain: start and goal drawn from `rng`, meeting the challenge, with a
/// reference path of the required length. Sets start (yaw along the first segment), goal, radius,
/// time limit, path and terrain {preset, seed}; leaves id, category and terrain params to the caller.
/// Returns nullopt after max_attempts failed draws. Deterministic for a given rng state.
std::optional<Route> random_route(const RoutePlanner& planner, Rng& rng);
/// The same, building the planner for one call.
std::optional<Route> random_route(const Terrain& terrain, const RouteOptions& options, Rng& rng);

}  // namespace offroad
