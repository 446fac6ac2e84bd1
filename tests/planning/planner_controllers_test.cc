#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <set>

#include "offroad/error.h"
#include "offroad/registry.h"
#include "planning/planner_controllers.h"
#include "planning_test_terrains.h"

namespace offroad {
namespace {

Route corridor_route() {
  Route r;
  r.id = "corridor";
  r.start = {0, 0, 0};
  r.goal = {55, 0};
  r.reference_path = {{0, 0}, {20, 0}, {40, 0}, {55, 0}};
  return r;
}

// Closes the loop through the planning model as the plant: enough to check the wiring.
struct Loop {
  double min_clearance = 1e30, final_x = 0;
  int steps = 0;
};
Loop drive(Controller& c, const Terrain& terrain, double seconds) {
  const Route route = corridor_route();
  EpisodeContext ctx;
  ctx.route = &route;
  ctx.terrain = &terrain;
  ctx.seed = 4;
  c.reset(ctx);
  auto grid = std::make_shared<TerrainGrid>();
  grid->build(terrain, 0.5, 8.0);
  const PlanningModel plant(ModelConfig{}, grid);
  ModelState s;
  Observation obs;
  Loop out;
  for (; out.steps * 0.1 < seconds; ++out.steps) {
    obs.state.pose = {s.x, s.y, s.yaw};
    obs.state.speed = s.speed;
    obs.state.steer_angle = s.steer * ctx.vehicle.max_steer_angle;
    obs.state.time = out.steps * 0.1;
    const Action a = c.act(obs);
    EXPECT_TRUE(std::isfinite(a.steer) && std::abs(a.steer) <= 1.0);
    EXPECT_TRUE(std::isfinite(a.throttle) && std::abs(a.throttle) <= 1.0);
    obs.previous_action = a;
    s = plant.simulate(s, {}, {a}).states.back();
    out.min_clearance = std::min(out.min_clearance, terrain.obstacles.back().footprint_distance(s.x, s.y));
  }
  out.final_x = s.x;
  return out;
}

TEST(PlannerControllers, RegistersAllSevenAndChecksTheirConfiguration) {
  ControllerRegistry registry;
  register_planning_controllers(registry);
  std::set<std::string> names;
  for (const auto& f : registry.factories()) names.insert(f.name);
  EXPECT_EQ(names, (std::set<std::string>{"mppi-d+pid", "cem-d+pid", "rlmppi-d+pid", "mppi-d*+pid", "cem-d*+pid",
                                          "rlmppi-d*+pid", "mppi-s+pid"}));
  auto dense = registry.create("mppi-d+pid");
  auto real_time = registry.create("mppi-d*+pid");
  EXPECT_EQ(dense->parameters().get_integer("dense_budget"), 16 * real_time->parameters().get_integer("dense_budget"));
  EXPECT_EQ(dense->parameters().get_integer("dense_threads"), 1);
  EXPECT_THROW(registry.create("cem-d+pid", {{"dense_elite_fraction", 0.0}}), InputError);
  EXPECT_THROW(registry.create("mppi-d+pid", {{"dense_temperature", 0.0}}), InputError);
}

TEST(PlannerControllers, DenseControllerReplansAtFiveHertzAndPassesTheBoulder) {
  const Terrain terrain = testing::corridor_with_boulder();
  PlannerController c("mppi-d*+pid", PlannerController::Algorithm::mppi, true);
  // the corridor's centreline is the guidance, so the dense planner alone must find the way round
  c.mutable_parameters().configure({{"guidance", "route"}}, "test");
  const Loop loop = drive(c, terrain, 9.0);
  EXPECT_GT(loop.final_x, 30.0);
  EXPECT_GT(loop.min_clearance, 0.5);
  ASSERT_NE(c.dense_planner(), nullptr);
  EXPECT_EQ(c.dense_planner()->budget() / c.dense_planner()->horizon(), c.dense_planner()->samples());
  EXPECT_FALSE(c.plan_view().waypoints.empty());
}

TEST(PlannerControllers, SparseControllerEmitsFarApartWaypointsToTheGoal) {
  const Terrain terrain = testing::flat(300);
  Route route = corridor_route();
  route.goal = {120, 0};
  route.reference_path = {{0, 0}, {60, 10}, {120, 0}};
  PlannerController c("mppi-s+pid", PlannerController::Algorithm::sparse_only, false);
  EpisodeContext ctx;
  ctx.route = &route;
  ctx.terrain = &terrain;
  c.reset(ctx);
  Observation obs;
  c.act(obs);
  const std::vector<Vec2> w = c.plan_view().waypoints;
  ASSERT_GE(w.size(), 3u);
  for (size_t i = 1; i + 1 < w.size(); ++i) EXPECT_NEAR((w[i] - w[i - 1]).norm(), 40.0, 1.0);
  EXPECT_LT((w.back() - route.goal).norm(), 10.0);
}

}  // namespace
}  // namespace offroad
