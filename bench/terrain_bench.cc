// Terrain generation runs once per episode, so it must stay far below the episode's own cost.
#include <benchmark/benchmark.h>

#include "scenario/route_generator.h"
#include "terrain/generator.h"
#include "terrain/traversability.h"

namespace offroad {
namespace {

const char* const kPresets[] = {"flat", "slopes", "obstacles", "hybrid"};

void BM_GenerateTerrain(benchmark::State& state) {
  const std::string preset = kPresets[state.range(0)];
  uint64_t seed = 0;
  for (auto _ : state) benchmark::DoNotOptimize(generate_terrain({preset, ++seed, nlohmann::json::object()}));
  state.SetLabel(preset);
}
BENCHMARK(BM_GenerateTerrain)->DenseRange(0, 3)->Unit(benchmark::kMillisecond);

void BM_TraversabilityMap(benchmark::State& state) {
  const Terrain terrain = generate_terrain({kPresets[state.range(0)], 1, nlohmann::json::object()});
  for (auto _ : state) benchmark::DoNotOptimize(TraversabilityMap(terrain, {}));
  state.SetLabel(kPresets[state.range(0)]);
}
BENCHMARK(BM_TraversabilityMap)->DenseRange(0, 3)->Unit(benchmark::kMillisecond);

// A training-time random route (planner built once per terrain, as a harness would).
void BM_RandomRoute(benchmark::State& state) {
  const Terrain terrain = generate_terrain({"hybrid", 1, nlohmann::json::object()});
  const RoutePlanner planner(terrain, RouteOptions{});
  Rng rng(1);
  for (auto _ : state) benchmark::DoNotOptimize(random_route(planner, rng));
}
BENCHMARK(BM_RandomRoute)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace offroad
