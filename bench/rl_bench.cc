// Environment steps per second of the DrivingEnv on 2 threads (8 envs), for the privileged teacher
// observation (no rendering) and the camera student observation (2 x 64x64 depth per step), on short
// routes of the flat preset. items_per_second = env steps/s. Policy inference is not included.
#include <benchmark/benchmark.h>

#include "core/thread_pool.h"
#include "learning/driving_env.h"

namespace offroad::learning {
namespace {

std::shared_ptr<const std::vector<DrivingRoute>> bench_routes() {
  static auto routes = [] {
    RouteOptions o;
    o.min_length_m = 30.0;
    o.max_length_m = 60.0;
    return std::make_shared<const std::vector<DrivingRoute>>(random_routes("flat", 8, 1, o, 42));
  }();
  return routes;
}

void run(benchmark::State& state, DrivingObservationKind kind) {
  ThreadPool pool(2);
  DrivingEnvConfig config;
  config.observation = kind;
  auto envs = make_driving_envs(bench_routes(), config, 8, &pool);
  envs->reset_all(1);
  nn::Matrix actions(2, envs->num_envs());
  for (int e = 0; e < envs->num_envs(); ++e) actions.col(e) << 0.1f * (e % 3 - 1), 0.6f;
  for (auto _ : state) benchmark::DoNotOptimize(envs->step(actions));
  state.SetItemsProcessed(state.iterations() * envs->num_envs());
}

void BM_DrivingEnvTeacherObservation(benchmark::State& state) { run(state, DrivingObservationKind::teacher); }
void BM_DrivingEnvStudentObservation(benchmark::State& state) { run(state, DrivingObservationKind::student); }

BENCHMARK(BM_DrivingEnvTeacherObservation)->Unit(benchmark::kMillisecond)->MinTime(3.0)->UseRealTime();
BENCHMARK(BM_DrivingEnvStudentObservation)->Unit(benchmark::kMillisecond)->MinTime(3.0)->UseRealTime();

}  // namespace
}  // namespace offroad::learning

BENCHMARK_MAIN();
