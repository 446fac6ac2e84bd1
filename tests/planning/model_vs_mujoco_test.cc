// The planning model against the MuJoCo vehicle: the same open-loop controls on flat ground, up a
// grade and across a side slope. This is the mismatch every planner here lives with; the test
// prints it (docs/planners.md quotes it) and bounds it so a change that breaks the correspondence
// (units, steering map, acceleration limits) fails.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "planning/planning_model.h"
#include "planning_test_terrains.h"
#include "sim/world.h"

namespace offroad {

namespace {

struct Mismatch {
  double position_m = 0, heading_deg = 0, speed_mps = 0, distance_m = 0;
};

Mismatch compare(const Terrain& terrain_value, const std::vector<Action>& controls, const char* label) {
  auto terrain = std::make_shared<const Terrain>(terrain_value);
  Route route;
  route.id = label;
  route.start = {-40.0, 0.0, 0.0};
  route.goal = {200.0, 0.0};
  route.time_limit_s = 1000;
  route.reference_path = {{-40.0, 0.0}, {200.0, 0.0}};
  World world(route, terrain);
  world.reset(0);

  ModelConfig config;
  config.vehicle = world.vehicle_info();
  config.dt = world.options().control_dt;
  auto grid = std::make_shared<TerrainGrid>();
  grid->build(*terrain, 0.5, 8.0);
  PlanningModel model(config, grid);
  ModelState start;
  start.x = route.start.x;
  start.y = route.start.y;
  start.yaw = route.start.yaw;
  const Rollout rollout = model.simulate(start, RolloutTarget{route.goal, route.start.position(), {1, 0}, 6.0, nullptr}, controls);

  Mismatch worst;
  for (size_t k = 0; k < controls.size(); ++k) {
    world.step(controls[k]);
    const VehicleState s = world.state();
    const ModelState& m = rollout.states[k + 1];
    worst.position_m = std::max(worst.position_m, std::hypot(s.pose.x - m.x, s.pose.y - m.y));
    worst.heading_deg = std::max(worst.heading_deg, std::abs(wrap_angle(s.pose.yaw - m.yaw)) * 180 / M_PI);
    worst.speed_mps = std::max(worst.speed_mps, std::abs(s.speed - m.speed));
  }
  worst.distance_m = world.distance_driven();
  std::printf("[model vs MuJoCo] %-10s over %.0f m: max position error %.2f m (%.1f%%), heading %.1f deg, speed %.2f m/s\n",
              label, worst.distance_m, worst.position_m, 100 * worst.position_m / std::max(worst.distance_m, 1e-9),
              worst.heading_deg, worst.speed_mps);
  return worst;
}

// accelerate, hold, turn left, straighten, brake: 12 s at 10 Hz
std::vector<Action> manoeuvre() {
  std::vector<Action> u;
  for (int k = 0; k < 120; ++k) {
    Action a;
    a.throttle = k < 30 ? 0.8 : k < 100 ? 0.3 : -0.6;
    a.steer = k >= 50 && k < 75 ? 0.4 : 0.0;
    u.push_back(a);
  }
  return u;
}

}  // namespace

TEST(ModelVsMujoco, FlatGround) {
  const Mismatch m = compare(testing::flat(400.0), manoeuvre(), "flat");
  EXPECT_GT(m.distance_m, 30.0);
  EXPECT_LT(m.position_m, 0.25 * m.distance_m);
  EXPECT_LT(m.heading_deg, 25.0);
  EXPECT_LT(m.speed_mps, 3.0);
}

TEST(ModelVsMujoco, UphillGrade) {
  // a 10 degree grade along +x
  const double g = std::tan(10.0 * M_PI / 180.0);
  const Mismatch m = compare(testing::surface(400.0, 1.0, [g](double x, double) { return g * (x + 200.0); }),
                             manoeuvre(), "grade-10");
  EXPECT_GT(m.distance_m, 20.0);
  EXPECT_LT(m.position_m, 0.3 * m.distance_m);
  EXPECT_LT(m.speed_mps, 3.5);
}

TEST(ModelVsMujoco, SideSlope) {
  // a 12 degree slope across the direction of travel
  const double g = std::tan(12.0 * M_PI / 180.0);
  const Mismatch m = compare(testing::surface(400.0, 1.0, [g](double, double y) { return g * (y + 200.0); }),
                             manoeuvre(), "side-12");
  EXPECT_GT(m.distance_m, 30.0);
  EXPECT_LT(m.position_m, 0.3 * m.distance_m);
}

}  // namespace offroad
