// Behaviour of the vehicle model and the World: physics sanity, terminations, the heightfield, errors.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <thread>

#include "core/paths.h"
#include "core/random.h"
#include "offroad/error.h"
#include "sim/world.h"

namespace offroad {
namespace {

constexpr double kDeg = M_PI / 180.0;

// A square-celled heightmap centred on (cx, cy) whose heights come from `f`.
std::shared_ptr<Terrain> make_terrain(int nx, int ny, double cell, const std::function<double(double, double)>& f,
                                      double cx = 0, double cy = 0) {
  auto t = std::make_shared<Terrain>();
  Heightmap& h = t->heightmap;
  h.nx = nx;
  h.ny = ny;
  h.cell = cell;
  h.x0 = cx - 0.5 * (nx - 1) * cell;
  h.y0 = cy - 0.5 * (ny - 1) * cell;
  h.z.resize(static_cast<size_t>(nx) * ny);
  for (int iy = 0; iy < ny; ++iy)
    for (int ix = 0; ix < nx; ++ix) h.at(ix, iy) = static_cast<float>(f(h.x0 + ix * cell, h.y0 + iy * cell));
  return t;
}

std::shared_ptr<Terrain> flat(int n = 121) {
  return make_terrain(n, n, 1.0, [](double, double) { return 0.0; });
}

Route straight_route(Pose2 start, double length, double time_limit = 120.0) {
  Route r;
  r.id = "test";
  r.category = "test";
  r.start = start;
  const Vec2 dir{std::cos(start.yaw), std::sin(start.yaw)};
  r.goal = start.position() + length * dir;
  r.goal_radius = 3.0;
  r.time_limit_s = time_limit;
  for (int i = 0; i <= 10; ++i) r.reference_path.push_back(start.position() + (length * i / 10.0) * dir);
  return r;
}

// A throttle that holds `target` m/s with a small proportional loop.
double hold_speed(const World& w, double target) { return std::clamp(0.6 * (target - w.state().speed), -1.0, 1.0); }

TEST(Vehicle, InfoComesFromTheModel) {
  World w(straight_route({0, 0, 0}, 40), flat());
  const VehicleInfo& v = w.vehicle_info();
  EXPECT_NEAR(v.wheelbase, 2.9, 0.05);
  EXPECT_NEAR(v.track, 1.65, 0.05);
  EXPECT_NEAR(v.mass, 2000, 50);
  EXPECT_NEAR(v.max_speed, 15, 1e-9);
  EXPECT_GT(v.cg_height, 0.7);
  EXPECT_LT(v.cg_height, 1.0);
  EXPECT_GT(v.max_steer_angle, 0.3);
  EXPECT_GT(v.max_acceleration, 2.0);
  EXPECT_GT(v.max_deceleration, 4.0);
  // the start state sits on its wheels: chassis origin (wheel-centre height) one radius above ground
  EXPECT_NEAR(w.state().z, 0.4, 0.03);
}

TEST(Vehicle, StaysPutOnFlatGroundWithoutInput) {
  World w(straight_route({3, -2, 0.7}, 40), flat());
  const VehicleState s0 = w.state();
  for (int i = 0; i < 100; ++i) ASSERT_EQ(w.step({}).outcome, Outcome::none);
  const VehicleState s1 = w.state();
  EXPECT_NEAR(s1.time, 10.0, 1e-6);
  EXPECT_LT(std::hypot(s1.pose.x - s0.pose.x, s1.pose.y - s0.pose.y), 0.05);
  EXPECT_NEAR(s1.z, s0.z, 0.02);  // no drop: the start state is settled
  EXPECT_NEAR(wrap_angle(s1.pose.yaw - s0.pose.yaw), 0.0, 0.01);
}

TEST(Vehicle, ReachesAndHoldsCommandedSpeed) {
  World w(straight_route({-50, 0, 0}, 100), flat(141));
  double worst = 0;
  for (int i = 0; i < 120; ++i) {
    w.step({0.0, hold_speed(w, 8.0)});
    if (i >= 80) worst = std::max(worst, std::abs(w.state().speed - 8.0));
  }
  EXPECT_LT(worst, 0.3);
  EXPECT_NEAR(w.state().lateral_speed, 0.0, 0.1);
}

TEST(Vehicle, TopSpeedIsLimited) {
  World w(straight_route({-90, 0, 0}, 180), make_terrain(201, 21, 1.0, [](double, double) { return 0.0; }));
  for (int i = 0; i < 130 && w.outcome() == Outcome::none; ++i) w.step({0.0, 1.0});
  EXPECT_LT(w.state().speed, 15.05);
  EXPECT_GT(w.state().speed, 12.0);
}

TEST(Vehicle, BrakesThenReversesWhenThrottleHeldNegative) {
  World w(straight_route({-50, 0, 0}, 100), flat(141));
  for (int i = 0; i < 30; ++i) w.step({0.0, hold_speed(w, 10.0)});
  const double v0 = w.state().speed;
  ASSERT_GT(v0, 8.0);
  double t_stop = -1;
  for (int i = 0; i < 60; ++i) {
    w.step({0.0, -1.0});
    if (t_stop < 0 && w.state().speed < 0.3) t_stop = w.time();
  }
  ASSERT_GT(t_stop, 0);
  EXPECT_LT(t_stop - 3.0, v0 / 4.0);  // decelerates at better than 4 m/s^2
  EXPECT_LT(w.state().speed, -1.0);   // then drives backwards
}

TEST(Vehicle, TurnRadiusMatchesGeometryAtLowSpeed) {
  WorldOptions circling;
  circling.stuck_time_s = 1e9;  // driving in circles makes no progress along the route
  World w(straight_route({0, -20, 0}, 40), flat(), circling);
  const double steer = 0.5;
  const VehicleInfo& v = w.vehicle_info();
  const double expected = v.wheelbase / std::tan(steer * v.max_steer_angle);
  std::vector<Vec2> rear_axle;
  for (int i = 0; i < 300; ++i) {
    w.step({steer, hold_speed(w, 3.0)});
    if (i >= 100) {
      const Pose2 p = w.state().pose;
      rear_axle.push_back(p.to_world({-0.5 * v.wheelbase, 0}));
    }
  }
  // algebraic circle fit: x^2 + y^2 + D x + E y + F = 0 by least squares
  double sxx = 0, sxy = 0, syy = 0, sx = 0, sy = 0, sxz = 0, syz = 0, sz = 0;
  const double n = static_cast<double>(rear_axle.size());
  for (Vec2 p : rear_axle) {
    const double z = p.x * p.x + p.y * p.y;
    sxx += p.x * p.x, sxy += p.x * p.y, syy += p.y * p.y, sx += p.x, sy += p.y;
    sxz += p.x * z, syz += p.y * z, sz += z;
  }
  // normal equations [sxx sxy sx; sxy syy sy; sx sy n] [D E F] = -[sxz syz sz]
  const double a[3][3] = {{sxx, sxy, sx}, {sxy, syy, sy}, {sx, sy, n}};
  const double b[3] = {-sxz, -syz, -sz};
  auto det3 = [](const double m[3][3]) {
    return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
           m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  };
  const double det = det3(a);
  double sol[3];
  for (int k = 0; k < 3; ++k) {
    double m[3][3];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) m[r][c] = c == k ? b[r] : a[r][c];
    sol[k] = det3(m) / det;
  }
  const double radius = std::sqrt(0.25 * (sol[0] * sol[0] + sol[1] * sol[1]) - sol[2]);
  ASSERT_EQ(w.outcome(), Outcome::none);
  EXPECT_NEAR(radius, expected, 0.15 * expected) << "expected " << expected;
  EXPECT_GT(w.state().yaw_rate, 0.0);  // positive steer turns left
}

TEST(Vehicle, ClimbsA25DegreeGradeFromRest) {
  const double grade = std::tan(25 * kDeg);
  auto ramp = make_terrain(121, 21, 1.0, [&](double x, double) { return grade * (x + 60); });
  World w(straight_route({-45, 0, 0}, 90), ramp);
  const VehicleState s0 = w.state();
  for (int i = 0; i < 100 && w.outcome() == Outcome::none; ++i) w.step({0.0, 1.0});
  const VehicleState s1 = w.state();
  EXPECT_EQ(w.outcome(), Outcome::none) << outcome_name(w.outcome());
  EXPECT_GT(s1.pose.x - s0.pose.x, 25.0);
  EXPECT_GT(s1.z - s0.z, 25.0 * grade);
  EXPECT_NEAR(s1.pitch, -25 * kDeg, 3 * kDeg);  // nose up
}

TEST(Vehicle, FastUphillTurnOnSteepSideSlopeRollsOver) {
  const double rise = std::tan(30 * kDeg);
  auto slope = make_terrain(241, 81, 1.0, [&](double, double y) { return rise * y; });
  World w(straight_route({-100, 0, 0}, 200), slope);
  // left (uphill) side up, a little more than the slope as the body leans on its downhill springs
  EXPECT_GT(w.state().roll, 30 * kDeg);
  EXPECT_LT(w.state().roll, 34 * kDeg);
  for (int i = 0; i < 30 && w.outcome() == Outcome::none; ++i) w.step({0.0, 1.0});
  ASSERT_EQ(w.outcome(), Outcome::none);
  for (int i = 0; i < 60 && w.outcome() == Outcome::none; ++i) w.step({1.0, 1.0});
  EXPECT_EQ(w.outcome(), Outcome::rollover);
  EXPECT_GT(w.max_abs_roll(), 1.0);
}

std::shared_ptr<Terrain> with_boulder() {
  auto t = flat();
  Obstacle b;
  b.shape = Obstacle::Shape::sphere;
  b.kind = "boulder";
  b.x = 15;
  b.y = 0;
  b.z = 0.6;
  b.size[0] = 1.2;
  t->obstacles.push_back(b);
  return t;
}

TEST(Vehicle, DrivingFastIntoABoulderIsDamage) {
  World w(straight_route({-30, 0, 0}, 60), with_boulder());
  StepResult r;
  for (int i = 0; i < 100 && w.outcome() == Outcome::none; ++i) r = w.step({0.0, 1.0});
  EXPECT_EQ(w.outcome(), Outcome::damage);
  EXPECT_NE(r.detail.find("boulder"), std::string::npos) << r.detail;
  EXPECT_GE(w.collisions(), 1);
  // once ended, steps do nothing
  const double t = w.time();
  EXPECT_EQ(w.step({0.0, 1.0}).outcome, Outcome::damage);
  EXPECT_EQ(w.time(), t);
}

TEST(Vehicle, CreepingIntoABoulderIsACollisionNotDamage) {
  World w(straight_route({5, 0, 0}, 60), with_boulder());
  int new_collisions = 0;
  for (int i = 0; i < 120 && w.outcome() == Outcome::none; ++i) new_collisions += w.step({0.0, hold_speed(w, 1.5)}).new_collisions;
  EXPECT_NE(w.outcome(), Outcome::damage);
  EXPECT_GE(w.collisions(), 1);
  EXPECT_EQ(new_collisions, w.collisions());
  EXPECT_LT(w.state().pose.x, 15.0 - 1.2);  // blocked by it
}

TEST(World, CollisionHeightfieldMatchesHeightmap) {
  // a smooth, asymmetric, non-square map off the origin, so swapped rows and columns would show
  auto t = make_terrain(
      81, 57, 0.5, [](double x, double y) { return 0.05 * x + 0.15 * y + 1.5 * std::sin(0.2 * x) * std::cos(0.13 * y); },
      7.0, -4.0);
  const Heightmap& h = t->heightmap;
  Route r = straight_route({7, -4, 0.3}, 5);
  World w(r, t);
  const int hfield_geom = mj_name2id(w.model(), mjOBJ_GEOM, "terrain_collision");
  ASSERT_GE(hfield_geom, 0);
  EXPECT_EQ(w.model()->geom_group[hfield_geom], 3);
  Rng rng(5);
  double worst = 0;
  for (int k = 0; k < 200; ++k) {
    const double x = rng.uniform(h.x0 + 0.5, h.x_max() - 0.5), y = rng.uniform(h.y0 + 0.5, h.y_max() - 0.5);
    if (std::hypot(x - 7, y + 4) < 3.5) continue;  // the car stands there
    const mjtNum pnt[3] = {x, y, 100.0}, down[3] = {0, 0, -1};
    // mj_rayHfield, because mj_ray in MuJoCo 2.2.2 ignores its group filter for heightfields
    const double dist = mj_rayHfield(w.model(), w.data(), hfield_geom, pnt, down);
    ASSERT_GT(dist, 0);
    worst = std::max(worst, std::abs((100.0 - dist) - h.height(x, y)));
  }
  EXPECT_LT(worst, 0.04);
  // the visual heightfield is the same surface, coarser, drawn but not collided with
  const int visual = mj_name2id(w.model(), mjOBJ_GEOM, "terrain_visual");
  ASSERT_GE(visual, 0);
  EXPECT_EQ(w.model()->geom_group[visual], 0);
  EXPECT_EQ(w.model()->geom_contype[visual] | w.model()->geom_conaffinity[visual], 0);
  const int vh = w.model()->geom_dataid[visual];
  EXPECT_EQ(w.model()->hfield_ncol[vh], 41);
  EXPECT_EQ(w.model()->hfield_nrow[vh], 29);
}

TEST(World, ModelHasWhatTheRendererNeeds) {
  World w(straight_route({0, 0, 0}, 40), flat(41));
  const mjModel* m = w.model();
  EXPECT_GE(mj_name2id(m, mjOBJ_CAMERA, "onboard"), 0);
  EXPECT_GE(mj_name2id(m, mjOBJ_BODY, "chassis"), 0);
  EXPECT_EQ(m->vis.global.offwidth, 1280);
  EXPECT_EQ(m->vis.global.offheight, 720);
  // depth range in metres: near a few cm, far beyond the map
  EXPECT_LT(m->vis.map.znear * m->stat.extent, 0.1);
  EXPECT_GT(m->vis.map.zfar * m->stat.extent, 300);
  for (int g = 0; g < m->ngeom; ++g) {
    if (m->geom_bodyid[g] == 0) continue;
    const bool collides = m->geom_contype[g] || m->geom_conaffinity[g];
    EXPECT_EQ(m->geom_group[g], collides ? 3 : 2) << "vehicle geom " << g;
  }
}

TEST(World, OutOfBoundsNearTheMapEdge) {
  World w(straight_route({45, 0, 0}, 100), flat());
  for (int i = 0; i < 100 && w.outcome() == Outcome::none; ++i) w.step({0.0, 1.0});
  EXPECT_EQ(w.outcome(), Outcome::out_of_bounds);
  EXPECT_GT(w.state().pose.x, 60 - 2.0 - 1.5);
}

TEST(World, TimeoutAtTheTimeLimit) {
  World w(straight_route({0, 0, 0}, 40, 2.0), flat());
  int steps = 0;
  while (w.outcome() == Outcome::none && steps < 100) {
    w.step({});
    ++steps;
  }
  EXPECT_EQ(w.outcome(), Outcome::timeout);
  EXPECT_EQ(steps, 20);
}

TEST(World, StuckWithoutProgress) {
  WorldOptions o;
  o.stuck_time_s = 3.0;
  World w(straight_route({0, 0, 0}, 40), flat(), o);
  int steps = 0;
  while (w.outcome() == Outcome::none && steps < 100) {
    w.step({});
    ++steps;
  }
  EXPECT_EQ(w.outcome(), Outcome::stuck);
  EXPECT_EQ(steps, 30);
}

TEST(World, SuccessInsideTheGoalRadiusAndProgressTracked) {
  World w(straight_route({-20, 5, 0}, 25), flat());
  for (int i = 0; i < 200 && w.outcome() == Outcome::none; ++i) w.step({0.0, hold_speed(w, 6.0)});
  EXPECT_EQ(w.outcome(), Outcome::success);
  EXPECT_NEAR(w.max_progress(), 25 - 3.0, 1.0);
  EXPECT_NEAR(w.distance_driven(), w.max_progress(), 0.5);
  // the completion tracker saw the same drive, on the route all along
  EXPECT_EQ(w.completion(), 1.0);
  EXPECT_NEAR(w.completion_tracker().corridor_progress(), w.max_progress(), 1e-9);
  EXPECT_LE(w.completion_tracker().min_goal_distance(), w.route().goal_radius);
  w.reset();
  EXPECT_EQ(w.outcome(), Outcome::none);
  EXPECT_EQ(w.time(), 0.0);
  EXPECT_NEAR(w.max_progress(), 0.0, 0.1);
  EXPECT_NEAR(w.completion(), 0.0, 0.01);
}

TEST(World, ProgressDoesNotJumpToANearbyLaterPartOfTheRoute) {
  // a hairpin: out along y = 0, back along y = 6
  Route r;
  r.id = "hairpin";
  r.start = {-40, 0, 0};
  r.goal = {-40, 6};
  r.reference_path = {{-40, 0}, {30, 0}, {30, 6}, {-40, 6}};
  World w(r, flat());
  for (int i = 0; i < 40; ++i) w.step({0.0, hold_speed(w, 5.0)});
  const double driven = w.state().pose.x + 40;
  EXPECT_NEAR(w.progress(), driven, 1.0);
}

TEST(World, ObservationRouteAndHeightPatch) {
  const double rise = std::tan(10 * kDeg);
  auto t = make_terrain(121, 121, 1.0, [&](double x, double) { return rise * x; });
  Obstacle box;
  box.shape = Obstacle::Shape::box;
  box.kind = "wall";
  box.x = 5;
  box.y = -10;
  box.z = rise * 5 + 0.5;
  box.size[0] = 1.0, box.size[1] = 1.0, box.size[2] = 1.0;
  t->obstacles.push_back(box);
  // heading +y: body-forward is world +y, body-left is world -x
  World w(straight_route({5, -20, M_PI / 2}, 40), t);
  ObservationSpec spec;
  Observation none = w.observe(spec);
  EXPECT_TRUE(none.route_ahead.empty());
  EXPECT_TRUE(none.height_patch.heights.empty());
  spec.route = true;
  spec.route_points = 5;
  spec.route_spacing = 2.0;
  spec.height_patch = true;
  spec.height_patch_size = 41;
  spec.height_patch_resolution = 0.5;
  const Observation o = w.observe(spec);
  ASSERT_EQ(o.route_ahead.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_NEAR(o.route_ahead[i].x, 2.0 * i, 0.2);
    EXPECT_NEAR(o.route_ahead[i].y, 0.0, 0.2);
  }
  const HeightPatch& p = o.height_patch;
  ASSERT_EQ(p.heights.size(), 41u * 41u);
  auto at = [&](int i, int j) { return p.heights[static_cast<size_t>(i) * 41 + j]; };
  // centre: the ground below the chassis origin; 5 m to the left (world -x) the ground is lower
  EXPECT_NEAR(at(20, 20), -0.4, 0.05);
  EXPECT_NEAR(at(20, 30) - at(20, 20), -5 * rise, 0.02);
  // the wall, 10 m ahead, shows as its top
  EXPECT_NEAR(at(40, 20) + o.state.z, box.top(), 0.02);
}

TEST(World, CompileErrorsCarryMuJoCosMessage) {
  std::string xml = read_file(data_path("models/vehicle.xml"));
  const std::string anchor = "<body name=\"chassis\"";
  ASSERT_NE(xml.find(anchor), std::string::npos);
  xml.replace(xml.find(anchor), anchor.size(), anchor + " bogus_attribute=\"1\"");
  WorldOptions o;
  o.vehicle_mjcf = xml;
  try {
    World w(straight_route({0, 0, 0}, 10), flat(41), o);
    FAIL() << "compiled a corrupted model";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bogus_attribute"), std::string::npos) << e.what();
  }

  auto bad = flat(41);
  Obstacle b;
  b.shape = Obstacle::Shape::box;
  b.x = 5;
  b.size[0] = 1, b.size[1] = -1, b.size[2] = 1;
  bad->obstacles.push_back(b);
  try {
    World w(straight_route({0, 0, 0}, 10), bad);
    FAIL() << "compiled a box with a negative size";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("obstacle_0"), std::string::npos) << e.what();
  }
}

TEST(World, ParallelWorldsMatchSequentialOnes) {
  auto t = make_terrain(121, 121, 1.0, [](double x, double y) { return 0.8 * std::sin(0.15 * x) * std::cos(0.1 * y); });
  const Route r = straight_route({-30, 0, 0.2}, 60);
  auto drive = [&](std::vector<double>* out) {
    World w(r, t);
    for (int i = 0; i < 60 && w.outcome() == Outcome::none; ++i)
      w.step({std::sin(0.3 * i), 0.5 + 0.5 * std::cos(0.2 * i)});
    out->assign(w.data()->qpos, w.data()->qpos + w.model()->nq);
    out->push_back(w.time());
  };
  std::vector<double> seq, par1, par2;
  drive(&seq);
  std::thread a(drive, &par1), b(drive, &par2);
  a.join();
  b.join();
  EXPECT_EQ(seq, par1);
  EXPECT_EQ(seq, par2);
}

TEST(World, RejectsBadOptions) {
  WorldOptions o;
  o.control_dt = 0.1;
  o.physics_dt = 0.003;
  EXPECT_THROW(World(straight_route({0, 0, 0}, 10), flat(41), o), InputError);
  EXPECT_THROW(World(straight_route({100, 0, 0}, 10), flat(41)), InputError);
  EXPECT_THROW(World(straight_route({0, 0, 0}, 10), nullptr), InputError);
}

}  // namespace
}  // namespace offroad
