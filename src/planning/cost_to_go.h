// A navigation function for the planners: the cost of the cheapest drivable path from every point of
// the map to the goal (Dijkstra over the planning grid, 8-connected), so a rollout's progress can be
// scored by how much of the real way is left instead of by the straight-line distance, which points
// a planner with a short horizon straight at the hill or ditch field between it and a goal beyond.
//
// The edge rule and cost are the route generator's A* (scenario/route_generator.cc) on the planning
// grid's own channels: a step is allowed when both ends keep the obstacle clearance, are not too steep
// for every heading, and the step's direction keeps the grade and side-slope limits at both ends; it
// costs its length x (1 + the A*'s slope-budget and obstacle-proximity penalties). A step that breaks
// the rule is not removed but costs `forbidden_factor` times its length, so the field is finite and
// slopes down towards the drivable ground everywhere (a vehicle that stands on a forbidden node still
// sees which way is out).
#pragma once

#include <vector>

#include "offroad/geometry.h"

namespace offroad {

class TerrainGrid;

struct CostToGoOptions {
  double max_grade_deg = 20.0;        ///< the route generator's limits (TraversabilityOptions)
  double max_side_slope_deg = 18.0;
  /// footprint distance a node keeps from obstacles and ditch (and steep) cells: above the planners' collision
  /// radius (half width + margin, 1.25 m), between the route generator's 2 m from obstacles and 1 m from ditches
  /// (the grid's one distance channel holds both)
  double obstacle_clearance_m = 1.5;
  double forbidden_factor = 10.0;     ///< cost per metre of a step that breaks the rule, in metres
  double spacing_m = 1.0;             ///< node spacing (a multiple of the grid's cell, at least one cell)
};

class CostToGo {
 public:
  /// The field of `goal` over `grid`. Throws InputError for options out of range.
  CostToGo(const TerrainGrid& grid, Vec2 goal, const CostToGoOptions& options = {});

  Vec2 goal() const { return goal_; }
  /// Bilinear between the nodes; points off the grid read its edge.
  float at(float x, float y) const;
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  float spacing() const { return spacing_; }

 private:
  Vec2 goal_;
  int nx_ = 0, ny_ = 0;
  float x0_ = 0, y0_ = 0, spacing_ = 1, inv_spacing_ = 1;
  std::vector<float> value_;
};

}  // namespace offroad
