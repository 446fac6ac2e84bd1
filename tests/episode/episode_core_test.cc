// The episode core (episode/episode_core.h) shared by evaluation and training: an evaluated
// controller's episode (run_episode) and the training env (DrivingEnv), started on the same route
// with the same seed and given the same action, observe the same thing, camera image included.
#include "episode/episode_core.h"

#include <gtest/gtest.h>

#include <limits>
#include <memory>
#include <vector>

#include "../short_suite.h"
#include "harness/episode.h"
#include "learning/driving_env.h"
#include "terrain/generator.h"

namespace offroad {
namespace {

using learning::DrivingEnv;
using learning::DrivingEnvConfig;
using learning::DrivingObservationKind;
using learning::DrivingRoute;

std::shared_ptr<const std::vector<DrivingRoute>> one_route() {
  const Route route = test::short_suite({}).routes.at(1);
  return std::make_shared<const std::vector<DrivingRoute>>(
      std::vector<DrivingRoute>{{route, std::make_shared<const Terrain>(generate_terrain(route.terrain))}});
}

// The student's depth camera and the privileged height patch, with guidance that plans nothing
DrivingEnvConfig camera_config() {
  DrivingEnvConfig config;
  config.observation = DrivingObservationKind::student;
  config.privileged_teacher = true;
  config.inputs.dense_source = learning::DenseSource::reference;
  config.inputs.sparse_source = learning::SparseSource::reference;
  config.inputs.camera_size = 32;
  return config;
}

// Observes as `spec` says, decides a fixed action, and keeps every observation it was given.
class Recorder : public Controller {
 public:
  Recorder(ObservationSpec spec, Action action) : spec_(spec), action_(action) {}
  std::string name() const override { return "recorder"; }
  ObservationSpec observation_spec() const override { return spec_; }
  void reset(const EpisodeContext&) override { seen.clear(); }
  std::vector<Observation> seen;

 protected:
  Action decide(const Observation& observation) override {
    seen.push_back(observation);
    return action_;
  }

 private:
  ObservationSpec spec_;
  Action action_;
};

void expect_same(const Observation& a, const Observation& b, const std::string& when) {
  const auto state = [](const Observation& o) {
    const VehicleState& s = o.state;
    return std::vector<double>{s.pose.x, s.pose.y, s.pose.yaw, s.z, s.roll, s.pitch, s.speed, s.lateral_speed,
                               s.vertical_speed, s.yaw_rate, s.steer_angle, s.time, s.wheel_speed[0],
                               s.wheel_speed[1], s.wheel_speed[2], s.wheel_speed[3], o.previous_action.steer,
                               o.previous_action.throttle};
  };
  EXPECT_EQ(state(a), state(b)) << when;
  const auto route = [](const Observation& o) {
    std::vector<double> xy;
    for (const Vec2& p : o.route_ahead) xy.insert(xy.end(), {p.x, p.y});
    return xy;
  };
  EXPECT_EQ(route(a), route(b)) << when;
  EXPECT_EQ(a.height_patch.size, b.height_patch.size) << when;
  EXPECT_EQ(a.height_patch.heights, b.height_patch.heights) << when;
  EXPECT_EQ(std::vector<int>({a.depth.width, a.depth.height, a.rgb.width}),
            std::vector<int>({b.depth.width, b.depth.height, b.rgb.width}))
      << when;
  EXPECT_EQ(a.depth.data, b.depth.data) << when;
  EXPECT_EQ(a.rgb.data, b.rgb.data) << when;
}

TEST(EpisodeCore, ATrainingEnvStepAndAnEvaluationStepObserveTheSame) {
  const auto routes = one_route();
  const DrivingEnvConfig config = camera_config();
  DrivingEnv env(routes, config);
  constexpr uint64_t kSeed = 5;
  env.reset(kSeed);
  const Observation env_start = env.last_observation();
  ASSERT_GT(env_start.depth.width, 0);
  ASSERT_FALSE(env_start.height_patch.heights.empty());

  const Action action{0.25, 0.75};
  std::vector<Observation> env_after;
  for (int k = 0; k < 3; ++k) {
    env.step({static_cast<float>(action.steer), static_cast<float>(action.throttle)});
    env_after.push_back(env.last_observation());
  }

  auto recorder = std::make_shared<Recorder>(env.observer().spec(), action);
  const DrivingRoute& r = routes->at(0);
  EpisodeOptions options;
  options.world = config.world;
  run_episode(r.route, r.terrain, recorder, kSeed, options);
  ASSERT_GE(recorder->seen.size(), 4u);
  expect_same(recorder->seen[0], env_start, "at the start");
  for (size_t k = 0; k < env_after.size(); ++k)
    expect_same(recorder->seen[k + 1], env_after[k], "after step " + std::to_string(k + 1));
}

TEST(EpisodeCore, TheTrainingEnvHoldsAPolicysActionToTheControllersContract) {
  DrivingEnv env(one_route(), camera_config());
  env.reset(1);
  env.step({2.0f, -0.5f});
  EXPECT_EQ(env.world()->previous_action().steer, 1.0);
  EXPECT_EQ(env.world()->previous_action().throttle, -0.5);
  EXPECT_EQ(env.last_observation().previous_action.steer, 1.0);
  EXPECT_THROW(env.step({std::numeric_limits<float>::quiet_NaN(), 0.0f}), std::runtime_error);
}

TEST(EpisodeCore, StartResetsTheWorldAndTheContextDescribesIt) {
  const auto routes = one_route();
  const DrivingRoute& r = routes->at(0);
  WorldOptions options;
  options.control_dt = 0.05;
  EpisodeCore core;
  EXPECT_FALSE(core.started());
  core.start(std::make_unique<World>(r.route, r.terrain, options), 3);
  ASSERT_TRUE(core.started());
  const Observation start = core.observe({});
  for (int k = 0; k < 10; ++k) core.step({0.0, 1.0});
  EXPECT_GT(core.world().distance_driven(), 0.0);

  const EpisodeContext context = core.context(99);
  EXPECT_EQ(context.route, &core.world().route());
  EXPECT_EQ(context.terrain, &core.world().terrain());
  EXPECT_EQ(context.vehicle.wheelbase, core.world().vehicle_info().wheelbase);
  EXPECT_EQ(context.control_dt, 0.05);
  EXPECT_EQ(context.seed, 99u);

  // the same World, handed back and started again, is at the start again
  const World* kept = &core.world();
  std::unique_ptr<World> world = core.release_world();
  EXPECT_FALSE(core.started());
  core.start(std::move(world), 3);
  EXPECT_EQ(&core.world(), kept);
  EXPECT_EQ(core.world().distance_driven(), 0.0);
  expect_same(core.observe({}), start, "after a second start");
}

}  // namespace
}  // namespace offroad
