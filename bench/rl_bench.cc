// Environment steps per second of the DrivingEnv on 2 threads (8 envs), for the privileged teacher
// observation (no rendering; dense waypoints from the reference path or from MPPI-d at two budgets)
// and the camera student observation (one 64x64 depth render per env step, MPPI-s waypoints), on
// short routes of the flat preset, on train-suite routes and on the `full` training profile's route
// list (train suite + random hybrid routes, ~60 terrains). items_per_second = env steps/s of wall
// time; steps_per_cpu_s = env steps per CPU second of the whole process (comparable on a loaded
// machine; two idle cores give about twice that). Policy inference is not included there;
// BM_StudentInference / BM_TeacherInference time one action on one core (items_per_second =
// actions/s). BM_StudentUpdateStep times one PPO minibatch of 256 (loss, backward) for the same
// network, on one thread (/serial) and as PpoTrainer::update runs it, 2 shards on 2 threads
// (/sharded), in wall time; BM_IqlUpdateStep one IQL gradient step (/sharded as IqlTrainer runs it,
// /serial with its policy pass on one thread) and BM_SacUpdateStep SAC's two losses' passes (/serial,
// /sharded).
//
// Run as `rl_bench` (bench_main.cc sets LP_NUM_THREADS=0, like the CLI).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <ctime>

#include "core/thread_pool.h"
#include "learning/driving_env.h"
#include "learning/policy_checkpoint.h"
#include "learning/training_pipeline.h"
#include "rl/actor_critic_pass.h"
#include "rl/iql.h"
#include "rl/losses.h"
#include "rl/sac.h"
#include "rl/sac_shards.h"
#include "scenario/suite.h"

namespace offroad::learning {
namespace {

std::shared_ptr<const std::vector<DrivingRoute>> flat_routes() {
  static auto routes = [] {
    RouteOptions o;
    o.min_length_m = 30.0;
    o.max_length_m = 60.0;
    return std::make_shared<const std::vector<DrivingRoute>>(random_routes("flat", 8, 1, o, 42));
  }();
  return routes;
}

// The first 8 routes of the train suite (8 distinct terrains: every reset rebuilds a World).
std::shared_ptr<const std::vector<DrivingRoute>> train_routes() {
  static auto routes = [] {
    Suite suite = load_suite("train");
    suite.routes.resize(8);
    return std::make_shared<const std::vector<DrivingRoute>>(routes_from_suite(suite));
  }();
  return routes;
}

// CPU seconds of the whole process (every thread), so figures on a loaded machine can be compared.
double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

// The routes of the `full` training profile: the train suite plus its random routes (~60 terrains).
std::shared_ptr<const std::vector<DrivingRoute>> full_profile_routes() {
  static auto routes = [] {
    const TrainingRoutes r = train_profile("full").routes;
    std::vector<DrivingRoute> all = routes_from_suite(load_suite("train"));
    std::vector<DrivingRoute> random =
        random_routes(r.random_preset, r.random_count, r.random_terrains, r.random_options, r.random_seed);
    all.insert(all.end(), random.begin(), random.end());
    return std::make_shared<const std::vector<DrivingRoute>>(std::move(all));
  }();
  return routes;
}

void run(benchmark::State& state, std::shared_ptr<const std::vector<DrivingRoute>> routes, DrivingEnvConfig config) {
  ThreadPool pool(2);
  auto envs = make_driving_envs(routes, config, 8, &pool);
  envs->reset_all(1);
  nn::Matrix actions(2, envs->num_envs());
  for (int e = 0; e < envs->num_envs(); ++e) actions.col(e) << 0.1f * (e % 3 - 1), 0.6f;
  const double cpu_start = process_cpu_seconds();
  for (auto _ : state) benchmark::DoNotOptimize(envs->step(actions));
  const double cpu = process_cpu_seconds() - cpu_start;
  const double steps = static_cast<double>(state.iterations()) * envs->num_envs();
  state.SetItemsProcessed(state.iterations() * envs->num_envs());
  // env steps per CPU second of the process: what two otherwise idle cores would reach (x2)
  state.counters["steps_per_cpu_s"] = cpu > 0 ? steps / cpu : 0.0;
}

DrivingEnvConfig teacher(DenseSource source, long long budget = 400000) {
  DrivingEnvConfig c;
  c.observation = DrivingObservationKind::teacher;
  c.inputs.dense_source = source;
  c.inputs.dense_budget = budget;
  return c;
}

DrivingEnvConfig student() {
  DrivingEnvConfig c;
  c.observation = DrivingObservationKind::student;
  return c;
}

void BM_TeacherReferenceGuidance(benchmark::State& s) { run(s, flat_routes(), teacher(DenseSource::reference)); }
void BM_TeacherMppiGuidance(benchmark::State& s) { run(s, flat_routes(), teacher(DenseSource::mppi)); }
void BM_TeacherMppiGuidanceRealTimeBudget(benchmark::State& s) {
  run(s, flat_routes(), teacher(DenseSource::mppi, 25000));
}
void BM_StudentObservation(benchmark::State& s) { run(s, flat_routes(), student()); }
void BM_StudentReferenceWaypoints(benchmark::State& s) {
  DrivingEnvConfig c = student();
  c.inputs.sparse_source = SparseSource::reference;
  run(s, flat_routes(), c);
}
void BM_TeacherTrainRoutes(benchmark::State& s) { run(s, train_routes(), teacher(DenseSource::mppi, 25000)); }
void BM_StudentTrainRoutes(benchmark::State& s) { run(s, train_routes(), student()); }
// Episode starts (8 envs reset on the pool, seeds drawing new routes each time): the per-episode
// work of the student env - a World for the route, a Renderer for it on the worker thread, the first
// MPPI-s plan and depth frame. items_per_second = episode starts/s; steps_per_cpu_s counts starts.
void BM_StudentEpisodeStarts(benchmark::State& state) {
  ThreadPool pool(2);
  auto envs = make_driving_envs(train_routes(), student(), 8, &pool);
  envs->reset_all(1);
  uint64_t seed = 2;
  const double cpu_start = process_cpu_seconds();
  for (auto _ : state) benchmark::DoNotOptimize(envs->reset_all(seed++));
  const double cpu = process_cpu_seconds() - cpu_start;
  state.SetItemsProcessed(state.iterations() * envs->num_envs());
  state.counters["steps_per_cpu_s"] = cpu > 0 ? state.iterations() * envs->num_envs() / cpu : 0.0;
}

void BM_TeacherFullProfileRoutes(benchmark::State& s) { run(s, full_profile_routes(), train_profile("full").env); }
void BM_StudentFullProfileRoutes(benchmark::State& s) {
  DrivingEnvConfig c = train_profile("full").env;
  c.observation = DrivingObservationKind::student;
  run(s, full_profile_routes(), c);
}

BENCHMARK(BM_TeacherReferenceGuidance)->Unit(benchmark::kMillisecond)->MinTime(3.0)->UseRealTime();
BENCHMARK(BM_TeacherMppiGuidance)->Unit(benchmark::kMillisecond)->MinTime(3.0)->UseRealTime();
BENCHMARK(BM_TeacherMppiGuidanceRealTimeBudget)->Unit(benchmark::kMillisecond)->MinTime(3.0)->UseRealTime();
BENCHMARK(BM_StudentObservation)->Unit(benchmark::kMillisecond)->MinTime(3.0)->UseRealTime();
BENCHMARK(BM_StudentReferenceWaypoints)->Unit(benchmark::kMillisecond)->MinTime(3.0)->UseRealTime();
// A fixed 300 steps per env on the route lists: every env's episode ends (stuck, at 150 steps)
// twice, so the per-episode work (World, Renderer, MPPI-s replanning) is in the figure.
BENCHMARK(BM_TeacherTrainRoutes)->Unit(benchmark::kMillisecond)->Iterations(300)->UseRealTime();
BENCHMARK(BM_StudentTrainRoutes)->Unit(benchmark::kMillisecond)->Iterations(300)->UseRealTime();
BENCHMARK(BM_StudentEpisodeStarts)->Unit(benchmark::kMillisecond)->Iterations(24)->UseRealTime();
BENCHMARK(BM_TeacherFullProfileRoutes)->Unit(benchmark::kMillisecond)->Iterations(300)->UseRealTime();
BENCHMARK(BM_StudentFullProfileRoutes)->Unit(benchmark::kMillisecond)->Iterations(300)->UseRealTime();

// One deterministic action of a freshly initialised network with the full profile's shapes.
void inference(benchmark::State& state, PolicyRole role) {
  const DrivingObservationConfig inputs;
  rl::ActorCriticConfig config;
  config.actor_hidden = config.critic_hidden = {128, 128};
  rl::ActorCritic network(policy_layout(role, inputs), 2, config, 1);
  rl::ObservationBatch batch = rl::ObservationBatch::zeros(network.layout(), 1);
  Rng rng(3);
  for (int i = 0; i < batch.vector.rows(); ++i) batch.vector(i, 0) = static_cast<float>(rng.uniform());
  for (int i = 0; i < batch.image.rows(); ++i) batch.image(i, 0) = static_cast<float>(rng.uniform());
  for (auto _ : state) benchmark::DoNotOptimize(network.act_deterministic(batch));
  state.SetItemsProcessed(state.iterations());
}
// One PPO minibatch step's loss and backward pass at 256, from a random minibatch.
void update_step(benchmark::State& state, bool sharded) {
  const DrivingObservationConfig inputs;
  rl::ActorCriticConfig config;
  config.actor_hidden = config.critic_hidden = {128, 128};
  rl::ActorCritic network(policy_layout(PolicyRole::student, inputs), 2, config, 1);
  const int n = 256;
  rl::Minibatch batch;
  batch.observations = rl::ObservationBatch::zeros(network.layout(), n);
  Rng rng(3);
  for (Eigen::Index i = 0; i < batch.observations.vector.size(); ++i)
    batch.observations.vector.data()[i] = static_cast<float>(rng.uniform(-1.0, 1.0));
  for (Eigen::Index i = 0; i < batch.observations.image.size(); ++i)
    batch.observations.image.data()[i] = static_cast<float>(rng.uniform());
  const rl::ActorCriticOutput out = network.forward(batch.observations.vector, batch.observations.image, nullptr);
  batch.actions = out.mean.array() + 0.3f;
  batch.old_log_probs = network.distribution().log_prob(out.mean, batch.actions).array() + 0.1f;
  batch.old_values = out.value;
  batch.advantages = nn::RowVector::LinSpaced(n, -1.0f, 1.0f);
  batch.returns = out.value.array() + 0.5f;
  ThreadPool pool(rl::kUpdateShards, ThreadPool::Caller::works);
  rl::ShardedPass shards(network, pool, rl::kUpdateShards);
  rl::SerialPass serial(network);
  rl::ActorCriticPass& pass = sharded ? static_cast<rl::ActorCriticPass&>(shards) : serial;
  for (auto _ : state) {
    network.zero_grad();
    benchmark::DoNotOptimize(rl::ppo_loss(pass, batch, rl::PpoLossConfig{}, true));
  }
  state.SetItemsProcessed(state.iterations() * n);
}
void BM_StudentUpdateStep(benchmark::State& s, bool sharded) { update_step(s, sharded); }
BENCHMARK_CAPTURE(BM_StudentUpdateStep, serial, false)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_StudentUpdateStep, sharded, true)->Unit(benchmark::kMillisecond)->UseRealTime();

// Random observations (vector in [-1, 1], image in [0, 1], privileged in [-1, 1]) for `layout`.
rl::ObservationBatch random_observations(const rl::ObservationLayout& layout, int n, Rng& rng) {
  rl::ObservationBatch b = rl::ObservationBatch::zeros(layout, n);
  for (nn::Matrix* m : {&b.vector, &b.privileged})
    for (Eigen::Index i = 0; i < m->size(); ++i) m->data()[i] = static_cast<float>(rng.uniform(-1.0, 1.0));
  for (Eigen::Index i = 0; i < b.image.size(); ++i) b.image.data()[i] = static_cast<float>(rng.uniform());
  return b;
}

// One IQL gradient step (IqlTrainer::update: V, policy, Q, targets) on a minibatch of 256 of a
// random teacher buffer, for the student network and the full profile's critics on the teacher's
// privileged observation; /sharded as update() runs it (the policy's passes on 2 shards), /serial
// its policy loss through a SerialPass (the critics' steps are the same in both).
void BM_IqlUpdateStep(benchmark::State& state, bool sharded) {
  const DrivingObservationConfig inputs;
  rl::ActorCriticConfig config;
  config.actor_hidden = config.critic_hidden = {128, 128};
  rl::ObservationLayout layout = policy_layout(PolicyRole::student, inputs);
  layout.privileged_size = policy_layout(PolicyRole::teacher, inputs).vector_size;
  rl::ActorCritic policy(policy_layout(PolicyRole::student, inputs), 2, config, 1);
  Rng rng(3);
  const int steps = 128, envs = 8, n = 256;
  rl::TeacherData data{rl::RolloutBuffer(steps, envs, layout, 2), {}, {}, {}, {}};
  data.buffer.observations = random_observations(layout, steps * envs, rng);
  data.last_observations = random_observations(layout, envs, rng);
  for (Eigen::Index i = 0; i < data.buffer.actions.size(); ++i)
    data.buffer.actions.data()[i] = static_cast<float>(rng.uniform(-1.0, 1.0));
  for (float& r : data.buffer.rewards) r = static_cast<float>(rng.uniform());
  rl::IqlConfig iql_config = train_profile("full").iql;
  rl::IqlTrainer iql(policy, data, iql_config);
  std::vector<int> indices(n);
  for (int& i : indices) i = static_cast<int>(rng.below(static_cast<uint64_t>(steps * envs)));
  const rl::IqlBatch batch = iql.batch(indices);
  rl::SerialPass serial(policy);
  for (auto _ : state) {
    if (sharded) {
      benchmark::DoNotOptimize(iql.update(batch));
    } else {
      // update()'s steps with the policy loss on one thread
      iql.value_network().zero_grad();
      benchmark::DoNotOptimize(iql.value_loss(batch, true));
      policy.zero_grad();
      benchmark::DoNotOptimize(iql.policy_loss(serial, batch, true));
      iql.q_network(0).zero_grad();
      iql.q_network(1).zero_grad();
      benchmark::DoNotOptimize(iql.q_loss(batch, true));
    }
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK_CAPTURE(BM_IqlUpdateStep, serial, false)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_IqlUpdateStep, sharded, true)->Unit(benchmark::kMillisecond)->UseRealTime();

// SAC's critic and actor losses with their backward passes (SacTrainer::update_on without the
// optimiser steps) on a minibatch of 256 for the full profile's camera SAC networks: /serial on one
// thread (rl/sac.h's functions), /sharded on 2 shards as SacTrainer runs them (rl/sac_shards.h).
void BM_SacUpdateStep(benchmark::State& state, bool sharded) {
  const DrivingObservationConfig inputs;
  const rl::ObservationLayout layout = policy_layout(PolicyRole::student, inputs);
  rl::SacAgent agent(layout, 2, train_profile("full").sac_network, 0.1, 1);
  Rng rng(3);
  const int n = 256;
  rl::ReplayBatch batch;
  batch.observations = random_observations(layout, n, rng);
  batch.next_observations = random_observations(layout, n, rng);
  batch.actions = nn::Matrix::Random(2, n);
  batch.rewards = nn::RowVector::Random(n);
  batch.terminated = nn::RowVector::Zero(n);
  const nn::Matrix noise = nn::Matrix::Random(2, n), next_noise = nn::Matrix::Random(2, n);
  ThreadPool pool(rl::kUpdateShards, ThreadPool::Caller::works);
  rl::SacShards shards(agent, pool, rl::kUpdateShards);
  for (auto _ : state) {
    agent.critic.zero_grad();
    benchmark::DoNotOptimize(sharded ? shards.critic_loss(batch, next_noise, 0.99, true)
                                     : rl::critic_loss(agent, batch, next_noise, 0.99, true));
    agent.actor.zero_grad();
    benchmark::DoNotOptimize(sharded ? shards.actor_loss(batch, noise, true) : rl::actor_loss(agent, batch, noise, true));
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK_CAPTURE(BM_SacUpdateStep, serial, false)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_SacUpdateStep, sharded, true)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StudentInference(benchmark::State& s) { inference(s, PolicyRole::student); }
void BM_TeacherInference(benchmark::State& s) { inference(s, PolicyRole::teacher); }
BENCHMARK(BM_StudentInference)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_TeacherInference)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace offroad::learning
