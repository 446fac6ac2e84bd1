// The trained teacher as RL+MPPI's prior: the observation it is shown in a model state matches what
// the World shows it in the same place, and an RL+MPPI controller configured with `prior: teacher`
// drives with it and rejects what it cannot use, naming it.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "../planning/planning_test_terrains.h"
#include "core/json_reader.h"
#include "harness/episode.h"
#include "rl/actor_critic.h"
#include "learning/driving_observation.h"
#include "learning/learned_controllers.h"
#include "offroad/registry.h"
#include "learning/teacher_prior.h"
#include "offroad/error.h"
#include "planning/planner_controllers.h"
#include "sim/world.h"

namespace offroad::learning {
namespace {

std::filesystem::path scratch(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("offroad_teacher_prior_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// an untrained teacher (and student) checkpoint of the default observation config
std::filesystem::path write_policy(const std::filesystem::path& dir, PolicyRole role) {
  DrivingObservationConfig inputs;
  rl::ActorCriticConfig config;
  config.actor_hidden = config.critic_hidden = {16};
  if (role == PolicyRole::student) config.encoder.convs = {{4, 8, 4}};
  rl::ActorCritic network(policy_layout(role, inputs), 2, config, 3);
  nn::TrainingMetadata meta;
  meta.method = role == PolicyRole::teacher ? "teacher" : "tadpo";
  const auto file = dir / (meta.method + ".ckpt");
  save_driving_policy(file, network, role, inputs, meta);
  return file;
}

Route straight_route(double length) { return offroad::testing::straight_route("prior_test", length, 30.0, 0.3); }

// Sets the actor's weights to zero: its mean output is then the base action (or 0 without a base).
void zero_actor(rl::ActorCritic& network) {
  network.visit_parameters("", [](const std::string& name, nn::Parameter& p) {
    if (name.find("actor") != std::string::npos) p.value.setZero();
  });
}

// Saves `network` as a `method` checkpoint at `file` and drives one episode of `route` with the
// registry's `method` controller loading it.
EpisodeRecord drive_checkpoint(const rl::ActorCritic& network, PolicyRole role, const DrivingObservationConfig& inputs,
                               const std::string& method, const std::filesystem::path& file, const Route& route,
                               const std::shared_ptr<const Terrain>& terrain, uint64_t seed) {
  nn::TrainingMetadata meta;
  meta.method = method;
  save_driving_policy(file, network, role, inputs, meta);
  ControllerRegistry registry;
  register_learning_controllers(registry);
  return run_episode(route, terrain, registry.create(method, {{"checkpoint", file.string()}}), seed);
}

TEST(TeacherPrior, ObservationOfAModelStateMatchesTheWorldsOnASlope) {
  // 12% up along x, 8% up along y: both pitch and roll under a yawed vehicle
  auto terrain = std::make_shared<const Terrain>(
      offroad::testing::surface(120.0, 1.0, [](double x, double y) { return 0.12 * x + 0.08 * y; }));
  const Route route = straight_route(40.0);
  World world(route, terrain);
  world.reset(0);
  for (int i = 0; i < 20; ++i) world.step({0.0, -1.0});  // settle on the suspension, braked

  const DrivingObservationConfig inputs;
  ObservationSpec spec;
  spec.height_patch = true;
  spec.height_patch_size = inputs.height_patch_size;
  spec.height_patch_resolution = inputs.height_patch_resolution_m;
  const Observation real = world.observe(spec);
  const VehicleInfo vehicle = world.vehicle_info();

  const auto dir = scratch("slope");
  TeacherRolloutPolicy prior(shared_teacher_policy(write_policy(dir, PolicyRole::teacher).string()), *terrain,
                             vehicle, route.goal);
  PlanRequest request;
  request.state = model_state_from(real, vehicle);
  request.guidance = route.reference_path;
  request.goal = route.goal;
  ModelConfig model_config;
  model_config.vehicle = vehicle;
  auto grid = std::make_shared<TerrainGrid>();
  grid->build(*terrain, 0.5, 8.0);
  const PlanningModel model(model_config, grid);
  prior.begin(request, RolloutTarget{route.goal, route.start.position(), {1, 0}, 6.0, nullptr}, model);
  const Observation synthetic = prior.observation_for(request.state);

  std::printf("[teacher prior] world roll %.4f pitch %.4f z %.3f | model state roll %.4f pitch %.4f z %.3f\n",
              real.state.roll, real.state.pitch, real.state.z, synthetic.state.roll, synthetic.state.pitch,
              synthetic.state.z);
  EXPECT_GT(std::abs(real.state.roll), 0.03);
  EXPECT_GT(std::abs(real.state.pitch), 0.05);
  EXPECT_NEAR(synthetic.state.roll, real.state.roll, 0.02);
  EXPECT_NEAR(synthetic.state.pitch, real.state.pitch, 0.02);
  EXPECT_NEAR(synthetic.state.z, real.state.z, 0.05);
  ASSERT_EQ(synthetic.height_patch.heights.size(), real.height_patch.heights.size());
  double worst = 0;
  for (size_t i = 0; i < real.height_patch.heights.size(); ++i)
    worst = std::max(worst, double(std::abs(synthetic.height_patch.heights[i] - real.height_patch.heights[i])));
  EXPECT_LT(worst, 0.08) << "height patch: the two differ by more than the chassis-height estimate";

  // the teacher vectors then differ only where the kinematic model has nothing to say
  const std::vector<Vec2> points = prior.dense_points_at(real.state.pose.position());
  const std::vector<float> a = teacher_features(inputs, real, points, route.goal);
  const std::vector<float> b = teacher_features(inputs, synthetic, points, route.goal);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 8; i < a.size(); ++i) EXPECT_NEAR(a[i], b[i], 0.05) << "feature " << i;
}

TEST(TeacherPrior, RlMppiDrivesWithTheTeacherPriorAndNamesWhatItRejects) {
  register_teacher_prior();
  const auto dir = scratch("controller");
  const auto teacher = write_policy(dir, PolicyRole::teacher);
  const auto student = write_policy(dir, PolicyRole::student);
  auto terrain = std::make_shared<const Terrain>(offroad::testing::flat(120.0));
  const Route route = straight_route(30.0);

  auto controller = std::make_shared<PlannerController>("rlmppi-d*+pid", rl_mppi_planner(), kRealTimeBudget);
  controller->mutable_parameters().configure({{"prior", "teacher"}, {"prior_checkpoint", teacher.string()},
                                              {"guidance", "route"}},
                                             "test");
  EpisodeOptions options;
  const EpisodeRecord record = run_episode(route, terrain, controller, 1, options);
  EXPECT_NE(record.outcome, Outcome::controller_error) << record.detail;
  // an untrained prior only seeds half the samples: MPPI's cost still brings the vehicle forward
  EXPECT_GT(record.completion, 0.3) << outcome_name(record.outcome) << " " << record.detail;

  EpisodeContext context;
  context.route = &route;
  context.terrain = terrain.get();
  PlannerController unknown("rlmppi-d*+pid", rl_mppi_planner(), kRealTimeBudget);
  unknown.mutable_parameters().configure({{"prior", "nonesuch"}}, "test");
  try {
    unknown.reset(context);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("nonesuch"), std::string::npos) << what;
    EXPECT_NE(what.find("pursuit"), std::string::npos) << what;
    EXPECT_NE(what.find("teacher"), std::string::npos) << what;
  }
  PlannerController wrong("rlmppi-d*+pid", rl_mppi_planner(), kRealTimeBudget);
  wrong.mutable_parameters().configure({{"prior", "teacher"}, {"prior_checkpoint", student.string()}}, "test");
  try {
    wrong.reset(context);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("tadpo.ckpt"), std::string::npos) << e.what();
  }
}


// A residual teacher (TeacherBase::pid) whose network outputs nothing is the PID tracker on the
// dense guidance: it drives to the goal before any training, where the same zeroed network
// without the base stands still. The base rows bypass the normaliser, whatever its statistics.
TEST(ResidualTeacher, ZeroNetworkOnThePidBaseDrivesToTheGoal) {
  const auto dir = scratch("residual");
  auto terrain = std::make_shared<const Terrain>(offroad::testing::flat(120.0));
  const Route route = straight_route(30.0);
  double completion[2] = {0, 0};
  for (const bool residual : {true, false}) {
    DrivingObservationConfig inputs;
    inputs.dense_source = DenseSource::reference;  // no MPPI-d: the test is about the base
    inputs.teacher_base = residual ? TeacherBase::pid : TeacherBase::none;
    rl::ActorCriticConfig config;
    config.actor_hidden = config.critic_hidden = {16};
    config.base_action_offset = teacher_base_offset(inputs);
    rl::ActorCritic network(teacher_layout(inputs), 2, config, 5);
    ASSERT_EQ(teacher_base_offset(inputs), residual ? teacher_observation_size(inputs) - 2 : -1);

    // statistics far from zero mean / unit variance: the base rows must come through unchanged
    nn::Matrix raw = nn::Matrix::Random(teacher_observation_size(inputs), 32) * 3.0f;
    raw.array() += 2.0f;
    network.update_normalizer(raw);
    const nn::Matrix x = network.normalize(raw);
    if (residual) {
      EXPECT_TRUE(x.bottomRows(2).isApprox(raw.bottomRows(2)));
      EXPECT_GT((x.topRows(8) - raw.topRows(8)).cwiseAbs().maxCoeff(), 0.5f);
    }
    zero_actor(network);
    const nn::Matrix mean = network.forward(x, nn::Matrix(), nullptr, false).mean;
    if (residual) EXPECT_TRUE(mean.isApprox(x.bottomRows(2)));
    else EXPECT_NEAR(mean.cwiseAbs().maxCoeff(), 0.0f, 1e-6f);

    const EpisodeRecord record = drive_checkpoint(network, PolicyRole::teacher, inputs, "teacher",
                                                  dir / (residual ? "residual.ckpt" : "plain.ckpt"), route, terrain, 2);
    completion[residual ? 0 : 1] = record.completion;
    if (residual)
      EXPECT_EQ(record.outcome, Outcome::success) << outcome_name(record.outcome) << " " << record.detail;
    else
      EXPECT_NE(record.outcome, Outcome::success);
  }
  std::printf("[residual teacher] completion with the pid base %.2f, without %.2f\n", completion[0], completion[1]);
  EXPECT_LT(completion[1], 0.2);
}

// The student's ablation (student_base pid): a zeroed network on the PID tracker of the sparse
// waypoints drives to the goal (as mppi-s+pid would); without the base it stands still. The base
// rows pass the normaliser unchanged, and the checkpoint's inputs make the controller rebuild them.
TEST(ResidualStudent, ZeroNetworkOnThePidBaseDrivesToTheGoal) {
  const auto dir = scratch("residual_student");
  auto terrain = std::make_shared<const Terrain>(offroad::testing::flat(120.0));
  const Route route = straight_route(30.0);
  double completion[2] = {0, 0};
  for (const bool residual : {true, false}) {
    DrivingObservationConfig inputs;
    inputs.sparse_source = SparseSource::reference;  // no MPPI-s: the test is about the base
    inputs.sparse_spacing_m = 10.0;
    inputs.student_base = residual ? TeacherBase::pid : TeacherBase::none;
    ASSERT_EQ(student_base_offset(inputs), residual ? student_vector_size(inputs) - 2 : -1);
    ASSERT_EQ(student_vector_size(inputs), 8 + 2 * inputs.sparse_points + (residual ? 2 : 0));
    rl::ActorCriticConfig config;
    config.actor_hidden = config.critic_hidden = {16};
    config.base_action_offset = student_base_offset(inputs);
    rl::ActorCritic network(student_layout(inputs), 2, config, 6);
    nn::Matrix raw = nn::Matrix::Random(student_vector_size(inputs), 16) * 3.0f;
    raw.array() += 2.0f;
    network.update_normalizer(raw);
    if (residual) {
      EXPECT_TRUE(network.normalize(raw).bottomRows(2).isApprox(raw.bottomRows(2)));
    }
    zero_actor(network);
    const EpisodeRecord record = drive_checkpoint(network, PolicyRole::student, inputs, "dagger",
                                                  dir / (residual ? "residual.ckpt" : "plain.ckpt"), route, terrain, 3);
    completion[residual ? 0 : 1] = record.completion;
    if (residual)
      EXPECT_EQ(record.outcome, Outcome::success) << outcome_name(record.outcome) << " " << record.detail;
    else
      EXPECT_NE(record.outcome, Outcome::success);
  }
  std::printf("[residual student] completion with the pid base %.2f, without %.2f\n", completion[0], completion[1]);
  EXPECT_LT(completion[1], 0.2);
}

// The student-sensor ablation (student_sensor height_patch): no image, the world's height patch in
// the student vector (scaled as the teacher's), an observer that asks for the patch and no depth
// render, and the setting round-trips through the checkpoint's JSON.
TEST(StudentSensor, HeightPatchStudentHasNoImageAndReadsTheTerrain) {
  DrivingObservationConfig inputs;
  inputs.sparse_source = SparseSource::reference;
  inputs.student_sensor = StudentSensor::height_patch;
  const rl::ObservationLayout layout = student_layout(inputs);
  EXPECT_FALSE(layout.has_image());
  EXPECT_EQ(layout.vector_size, 8 + 2 * inputs.sparse_points + inputs.height_patch_size * inputs.height_patch_size);
  const DrivingObservationConfig back = driving_observation_config_from_json(
      JsonField(to_json(inputs), "inputs", ""));
  EXPECT_EQ(back.student_sensor, StudentSensor::height_patch);

  DrivingObserver observer(inputs, /*teacher=*/false, /*student=*/true);
  EXPECT_TRUE(observer.spec().height_patch);
  EXPECT_FALSE(observer.spec().depth);
  auto terrain = std::make_shared<const Terrain>(offroad::testing::flat(120.0));
  const Route route = straight_route(30.0);
  World world(route, terrain);
  world.reset(1);
  EpisodeContext context;
  context.route = &world.route();
  context.terrain = &world.terrain();
  context.vehicle = world.vehicle_info();
  context.control_dt = 0.1;
  observer.reset(context);
  const Observation obs = world.observe(observer.spec());
  const auto assembled = observer.assemble(obs);
  ASSERT_EQ(static_cast<int>(assembled.student.size()), layout.vector_size);
  EXPECT_TRUE(assembled.image.empty());
  const int patch = inputs.height_patch_size * inputs.height_patch_size;
  for (int k = 0; k < patch; ++k)
    EXPECT_FLOAT_EQ(assembled.student[layout.vector_size - patch + k],
                    std::clamp(obs.height_patch.heights[k] / 2.0f, -5.0f, 5.0f));
}

}  // namespace
}  // namespace offroad::learning
