// Where the vehicle can drive: slope, side-slope, ditch and obstacle limits on a terrain.
//
// One model serves the route generator (A* over the grid), the feasibility check of committed
// routes and the PNG overlay, so "feasible" means the same thing everywhere.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "offroad/geometry.h"
#include "offroad/terrain.h"

namespace offroad {

/// Limits derived from the vehicle (about 2 t, track 1.65 m, cg 0.9 m, climbs 25 degree grades):
/// margins below what it can do, so a tracker that wobbles a little still stays safe.
struct TraversabilityOptions {
  double max_grade_deg = 20.0;        ///< slope along the direction of travel
  double max_side_slope_deg = 18.0;   ///< slope across the direction of travel (rollover)
  double obstacle_clearance_m = 2.0;  ///< min footprint distance from the vehicle centre (half width + margin)
  /// A sample is a ditch cell when it lies this far below the mean of two samples ditch_span_m apart
  /// on either side (along x, y or a diagonal): a sharp local drop that a ramp or a hill never makes.
  double ditch_drop_m = 0.4;
  double ditch_span_m = 3.0;
  double ditch_clearance_m = 1.0;     ///< the vehicle centre stays this far from ditch cells
  double edge_margin_m = 10.0;        ///< and this far from the map edge
};

/// The traversability of every grid sample of a terrain.
class TraversabilityMap {
 public:
  TraversabilityMap(const Terrain& terrain, const TraversabilityOptions& options);

  const Terrain& terrain() const { return *terrain_; }
  const TraversabilityOptions& options() const { return options_; }
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  size_t index(int ix, int iy) const { return static_cast<size_t>(iy) * nx_ + ix; }
  Vec2 position(int ix, int iy) const;

  /// Smoothed surface gradient at a sample (central differences).
  Vec2 gradient(int ix, int iy) const { return gradient_[index(ix, iy)]; }
  /// Gradient interpolated bilinearly between samples.
  Vec2 gradient_at(Vec2 p) const;
  /// Whether the sample itself is a ditch cell (before the clearance is added).
  bool is_ditch(int ix, int iy) const { return ditch_[index(ix, iy)] != 0; }
  /// Whether the sample is too steep for every heading (its gradient beyond both the grade and the
  /// side-slope limit at once; the "too steep" of the terrain map).
  bool is_too_steep(int ix, int iy) const { return gradient_[index(ix, iy)].norm() > tan_any_; }
  /// Ditch-ness interpolated between samples: > 0.5 counts as in a ditch.
  double ditch_at(Vec2 p, bool with_clearance) const;
  /// Footprint distance from a sample to the nearest obstacle (capped at a few metres).
  double obstacle_distance(int ix, int iy) const { return obstacle_distance_[index(ix, iy)]; }
  /// Whether the vehicle centre may stand on the sample in some heading: inside the edge margin,
  /// clear of obstacles by `extra_clearance_m` more than the option, clear of ditches, and not so
  /// steep that no heading meets both the grade and the side-slope limit.
  bool passable(int ix, int iy, double extra_clearance_m = 0.0) const;
  /// Whether travel along unit direction `d` at gradient `g` respects the grade and side limits.
  bool heading_ok(Vec2 g, Vec2 d) const;
  /// Number of ditch samples.
  int ditch_cell_count() const;

 private:
  const Terrain* terrain_;
  TraversabilityOptions options_;
  int nx_, ny_;
  double tan_grade_, tan_side_, tan_any_;
  std::vector<Vec2> gradient_;
  std::vector<unsigned char> ditch_, ditch_inflated_;
  std::vector<float> obstacle_distance_;
};

/// The route generator's heading rule: travel along unit direction `d` over surface gradient `g` keeps
/// the grade within `tan_grade` and the side slope within `tan_side` (tangents of the limits).
inline bool heading_within(Vec2 g, Vec2 d, double tan_grade, double tan_side) {
  return std::abs(g.dot(d)) <= tan_grade && std::abs(g.cross(d)) <= tan_side;
}

/// The eight moves between grid samples of the route generator's A*, in its order (the planners'
/// cost-to-go field uses the same).
inline constexpr int kGridMoves[8][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {1, -1}, {-1, 1}, {-1, -1}};

/// The route generator's A* step penalty at a point with surface gradient `g` and footprint obstacle
/// distance `clearance_m`, for travel along unit direction `d`: the share of the grade and side-slope
/// budget used, squared (x 2), plus the proximity to obstacles within 4 m beyond `min_clearance_m`,
/// squared (x 3). A step of length L costs L x (1 + the mean penalty of its two ends). The planners'
/// cost-to-go field (planning/cost_to_go.h) charges the same.
inline double traversal_penalty(Vec2 g, Vec2 d, double clearance_m, double tan_grade, double tan_side,
                                double min_clearance_m) {
  const double along = g.dot(d) / tan_grade, across = g.cross(d) / tan_side;
  const double near = std::max(0.0, 1.0 - (clearance_m - min_clearance_m) / 4.0);
  return 2.0 * (along * along + across * across) + 3.0 * near * near;
}

/// Whether a path (polyline) is drivable: every point 0.25 cell apart along it is inside the edge
/// margin, clear of obstacles and ditches, and within the grade / side-slope limits for the
/// direction of travel. On failure `why` (if given) says where and what.
bool path_is_feasible(const Terrain& terrain, const std::vector<Vec2>& path, const TraversabilityOptions& options,
                      std::string* why = nullptr);
/// The same against a prebuilt map (faster when many paths are checked on one terrain).
bool path_is_feasible(const TraversabilityMap& map, const std::vector<Vec2>& path, std::string* why = nullptr);

}  // namespace offroad
