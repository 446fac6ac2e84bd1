// The cost-to-go field (planning/cost_to_go.h) and what it is for: the sparse planner routing round
// ground too steep to drive instead of heading straight at a goal beyond it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "core/random.h"
#include "offroad/error.h"
#include "planning/cost_to_go.h"
#include "planning/planning_model.h"
#include "harness/episode.h"
#include "planning/mppi.h"
#include "planning/planner_controllers.h"
#include "planning/sparse_planner.h"
#include "scenario/suite.h"
#include "terrain/generator.h"
#include "planning_test_terrains.h"
#include "terrain/traversability.h"

namespace offroad {
namespace {

using testing::flat;
using testing::surface;
using testing::wall;

TerrainGrid grid_of(const Terrain& t, bool steep_obstacles = true) {
  TerrainGrid g;
  g.build(t, 0.5, 8.0, steep_obstacles);
  return g;
}

// a cone 15 m high with 35-degree flanks (too steep for any heading: the limit is about 26 degrees)
// centred on the origin of a 200 m map
Terrain steep_hill() {
  const double tan35 = std::tan(35.0 * M_PI / 180.0);
  return surface(200, 1.0, [=](double x, double y) { return std::max(0.0, 15.0 - std::hypot(x, y) * tan35); });
}

TEST(CostToGo, IsTheDistanceToTheGoalOnOpenGround) {
  const TerrainGrid g = grid_of(flat(120));
  const CostToGo field(g, {10.0, 0.0});
  EXPECT_NEAR(field.at(10, 0), 0.0, 1e-4);
  for (const Vec2 p : {Vec2{-40, 0}, Vec2{10, 45}, Vec2{-30, -30}, Vec2{37.5, 12.25}}) {
    const double d = (p - Vec2{10, 0}).norm();
    // an 8-connected grid overestimates off its eight directions by at most 8.3%
    EXPECT_GE(field.at(p.x, p.y), d - 0.75) << p.x << ", " << p.y;
    EXPECT_LE(field.at(p.x, p.y), 1.083 * d + 0.75) << p.x << ", " << p.y;
  }
  // bilinear between nodes, so continuous
  EXPECT_NEAR(field.at(-20.25, 3.5), 0.5 * (field.at(-20.5, 3.5) + field.at(-20.0, 3.5)), 0.3);
  EXPECT_THROW(CostToGo(g, {10, 0}, CostToGoOptions{20, 18, 1.5, 0.5, 1.0}), InputError);
  EXPECT_THROW(CostToGo(g, {NAN, 0}), InputError);
}

TEST(CostToGo, CountsTheWayRoundAWallAndStaysFiniteInsideIt) {
  // a wall 60 m long across the way at x = 0 (y in [-30, 30]); the goal 20 m behind it
  Terrain t = flat(160);
  t.obstacles.push_back(wall(0.0, 0.0, 30.0, M_PI / 2));
  const TerrainGrid g = grid_of(t);
  const CostToGo field(g, {20.0, 0.0});
  // from 20 m in front: round an end of the wall (~2 x sqrt(20^2 + 32^2) = 75 m), not the 40 m through it
  const double behind = field.at(-20, 0);
  EXPECT_GT(behind, 70.0);
  EXPECT_LT(behind, 1.15 * 2 * std::hypot(20.0, 32.0));
  // on the wall itself the value is finite and the way off it is downhill in the field
  const float on_wall = field.at(0.0, 0.0);
  EXPECT_TRUE(std::isfinite(on_wall));
  EXPECT_GT(on_wall, field.at(1.0, 0.0) - 1e-3);
  EXPECT_GT(on_wall, field.at(3.0, 0.0));
}

TEST(TerrainGrid, TooSteepCellsCountAsObstaclesOnlyWhenAsked) {
  const Terrain hill = steep_hill();
  const TraversabilityMap map(hill, TraversabilityOptions{});
  ASSERT_TRUE(map.is_too_steep(100 + 10, 100));   // sample (10, 0): on the flank
  ASSERT_FALSE(map.is_too_steep(100 + 40, 100));  // flat ground
  EXPECT_LT(grid_of(hill, true).at(10, 0).obstacle_distance, 0.6);
  EXPECT_FLOAT_EQ(grid_of(hill, false).at(10, 0).obstacle_distance, 8.0);
  EXPECT_FLOAT_EQ(grid_of(hill, true).at(60, 0).obstacle_distance, 8.0);
}

// The distance channel against the definition, on a bundled slopes terrain with ditch-free ridges and
// hills: the nearest ditch or too-steep sample by brute force, obstacles' footprints and the cap.
TEST(TerrainGrid, SteepAndDitchDistancesAreExact) {
  const Suite suite = load_suite("validation");
  const Terrain terrain = generate_terrain(suite.routes[6].terrain);
  const TraversabilityMap map(terrain, TraversabilityOptions{});
  std::vector<Vec2> sources;
  for (int iy = 0; iy < map.ny(); ++iy)
    for (int ix = 0; ix < map.nx(); ++ix)
      if (map.is_ditch(ix, iy) || map.is_too_steep(ix, iy)) sources.push_back(map.position(ix, iy));
  ASSERT_GT(sources.size(), 1000u);
  const TerrainGrid grid = grid_of(terrain);
  Rng rng(3);
  int near = 0;
  for (int i = 0; i < 400; ++i) {
    const Vec2 p{std::round(rng.uniform(-120, 120) * 2) / 2, std::round(rng.uniform(-120, 120) * 2) / 2};  // nodes
    double d = 8.0;
    for (const Vec2& q : sources) d = std::min(d, (p - q).norm());
    for (const Obstacle& o : terrain.obstacles) d = std::min(d, o.footprint_distance(p.x, p.y));
    near += d < 8.0;
    EXPECT_NEAR(grid.at(p.x, p.y).obstacle_distance, d, 1e-4) << p.x << ", " << p.y;
  }
  EXPECT_GT(near, 40);
}

// validation-07 and validation-04, slopes routes mppi-d+pid failed before the field: the car left the
// reference path heading for the goal over the ridges between and stalled on a flank (docs/planners.md,
// "Failures on slopes"). Whole MuJoCo episodes, the planners as before (straight-line progress, steep
// ground only the slope term) and as now (the defaults).
EpisodeRecord drive(const std::string& id, bool before) {
  const Suite suite = load_suite("validation");
  const auto it = std::find_if(suite.routes.begin(), suite.routes.end(), [&](const Route& r) { return r.id == id; });
  EXPECT_NE(it, suite.routes.end());
  auto controller = std::make_shared<PlannerController>("mppi-d+pid", dense_planner<MppiPlanner>(), kDenseBudget);
  if (before)
    controller->mutable_parameters().configure(
        {{"sparse_cost_to_go", false}, {"sparse_steep_obstacles", false}, {"dense_steep_obstacles", false}}, "test");
  return run_episode(*it, std::make_shared<const Terrain>(generate_terrain(it->terrain)), controller, 0);
}

TEST(SparsePlanner, TheExpertDrivesRoundTheRidgesItStalledOnBefore) {
  for (const char* id : {"validation-07", "validation-04"}) {
    const EpisodeRecord before = drive(id, true), now = drive(id, false);
    EXPECT_NE(before.outcome, Outcome::success) << id << " (the failure this test is about no longer happens)";
    EXPECT_EQ(now.outcome, Outcome::success) << id << ": " << outcome_name(now.outcome) << " " << now.detail;
    EXPECT_GT(now.completion, 0.97) << id;
  }
}

}  // namespace
}  // namespace offroad
