// The one policy checkpoint format (policy_checkpoint.h) and the one learned controller over it: a
// SAC actor saved with its training state loads back as the same policy (the same actions) and
// drives as its method's controller; the bundled SAC-family checkpoints are in that format; a
// teacher must be an actor-critic.
#include <gtest/gtest.h>

#include <filesystem>

#include "../planning/planning_test_terrains.h"
#include "../temp_dir.h"
#include "core/paths.h"
#include "harness/episode.h"
#include "learning/learned_controllers.h"
#include "learning/policy_checkpoint.h"
#include "nn/checkpoint.h"
#include "offroad/error.h"
#include "offroad/registry.h"
#include "rl/sac.h"

namespace offroad::learning {
namespace {

// A small camera student: reference-path waypoints (no MPPI-s in the test), a 16-pixel camera.
DrivingObservationConfig small_student_inputs() {
  DrivingObservationConfig inputs;
  inputs.sparse_source = SparseSource::reference;
  inputs.camera_size = 16;
  return inputs;
}

rl::SacNetworkConfig small_sac_network() {
  rl::SacNetworkConfig network;
  network.actor_hidden = network.critic_hidden = {16};
  network.encoder.convs = {{4, 8, 4}};
  return network;
}

rl::ObservationBatch random_observations(const rl::ObservationLayout& layout, int n, Rng& rng) {
  rl::ObservationBatch batch = rl::ObservationBatch::zeros(layout, n);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < layout.vector_size; ++i) batch.vector(i, j) = static_cast<float>(rng.normal());
    for (int i = 0; i < layout.image_size(); ++i) batch.image(i, j) = static_cast<float>(rng.uniform(0.0, 1.0));
  }
  return batch;
}

TEST(PolicyCheckpoint, SacActorRoundTripsWithItsTrainingStateAndDrives) {
  const auto dir = test::temp_dir("policy_checkpoint/sac");
  const DrivingObservationConfig inputs = small_student_inputs();
  const rl::ObservationLayout layout = student_layout(inputs);
  rl::SacAgent agent(layout, 2, small_sac_network(), 0.2, 11);
  Rng rng(3);
  agent.actor.update_normalizer(random_observations(layout, 40, rng).vector * 3.0f);
  nn::TrainingMetadata meta;
  meta.method = "sac";
  meta.extra = {{"log_alpha", agent.log_alpha.value(0, 0)}};
  const auto file = dir / "policy.ckpt";
  save_driving_policy(file, agent.actor, PolicyRole::student, inputs, meta,
                      {{"critic", &agent.critic}, {"target_critic", &agent.target_critic}});

  const DrivingPolicy loaded = load_driving_policy(file, PolicyRole::student);
  EXPECT_EQ(loaded.metadata.method, "sac");
  EXPECT_EQ(loaded.inputs.camera_size, 16);
  ASSERT_NE(dynamic_cast<const rl::SacActor*>(loaded.network.get()), nullptr) << "the module's type says SacActor";
  const rl::ObservationBatch obs = random_observations(layout, 5, rng);
  const nn::Matrix before = agent.actor.act_deterministic(obs), after = loaded.network->act_deterministic(obs);
  EXPECT_EQ((before - after).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_LE(after.cwiseAbs().maxCoeff(), 1.0f);
  // the training state is kept beside the policy, in the checkpoint's one layout
  const nn::CheckpointReader reader(file);
  EXPECT_TRUE(reader.has_module("policy") && reader.has_module("critic") && reader.has_module("target_critic"));
  EXPECT_TRUE(reader.metadata().extra.contains("network") && !reader.metadata().extra.contains("sac_network"));

  // the sac controller (the one LearnedController) drives from it
  auto terrain = std::make_shared<const Terrain>(offroad::testing::flat(80.0));
  const Route route = offroad::testing::straight_route("sac_checkpoint", 20.0, 3.0);
  ControllerRegistry registry;
  register_learning_controllers(registry);
  const EpisodeRecord record = run_episode(route, terrain, registry.create("sac", {{"checkpoint", file.string()}}), 1);
  EXPECT_NE(record.outcome, Outcome::controller_error) << record.detail;
  EXPECT_GT(record.decisions, 1);

  // a teacher is an actor-critic (it labels the teacher buffer with its critic): a SAC actor saved
  // as a teacher is refused by name
  save_driving_policy(dir / "sac_teacher.ckpt", agent.actor, PolicyRole::teacher, inputs, meta);
  try {
    load_driving_policy(dir / "sac_teacher.ckpt", PolicyRole::teacher);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("sac_teacher.ckpt: its teacher policy is no actor-critic"), std::string::npos)
        << e.what();
  }
}

TEST(PolicyCheckpoint, TheBundledSacCheckpointsAreInTheOneFormat) {
  for (const std::string method : {"sac", "sac+teacher"}) {
    SCOPED_TRACE(method);
    const std::filesystem::path file = default_checkpoint(method);
    const DrivingPolicy policy = load_driving_policy(file, PolicyRole::student);
    EXPECT_EQ(policy.metadata.method, method);
    const auto* actor = dynamic_cast<const rl::SacActor*>(policy.network.get());
    ASSERT_NE(actor, nullptr);
    EXPECT_EQ(actor->config().actor_hidden, (std::vector<int>{128, 128}));
    EXPECT_EQ(actor->layout().vector_size, student_layout(policy.inputs).vector_size);
    const nn::CheckpointReader reader(file);
    EXPECT_EQ(reader.module_names(), (std::vector<std::string>{"critic", "policy", "target_critic"}));
    EXPECT_TRUE(reader.metadata().extra.contains("log_alpha"));
  }
}

}  // namespace
}  // namespace offroad::learning
