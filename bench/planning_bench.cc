// Speed of the planning model and the dense planners.
//
//   model steps/s:  BM_ModelSteps/threads:{1,2}  (items_per_second = samples x steps with all costs)
//   one replan:     BM_Replan/<planner>           at the default budget on one core
//   per episode:    BM_GridBuild/steep:{0,1}      the planning grid of a slopes terrain, too-steep cells
//                                                 as obstacles or not
//                   BM_CostToGo                   the sparse planner's cost-to-go field (once per goal)
//   sparse replan:  BM_Replan_MppiS/cost_to_go:{0,1}  MPPI-s at its default budget, one core
#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>
#include <vector>

#include "core/random.h"
#include "core/thread_pool.h"
#include "planning/cem.h"
#include "planning/cost_to_go.h"
#include "planning/mppi.h"
#include "planning/planning_model.h"
#include "planning/sparse_planner.h"
#include "scenario/suite.h"
#include "terrain/generator.h"

namespace offroad {
namespace {

// A 400 m x 400 m map at 1 m with rolling hills and a boulder field: realistic cache behaviour.
Terrain bench_terrain() {
  Terrain t;
  Heightmap& h = t.heightmap;
  h.nx = h.ny = 401;
  h.cell = 1.0;
  h.x0 = h.y0 = -200.0;
  h.z.resize(static_cast<size_t>(h.nx) * h.ny);
  for (int iy = 0; iy < h.ny; ++iy)
    for (int ix = 0; ix < h.nx; ++ix)
      h.at(ix, iy) = static_cast<float>(2.0 * std::sin(0.05 * ix) * std::cos(0.04 * iy) + 0.3 * std::sin(0.5 * ix + 0.3 * iy));
  Rng rng(5);
  for (int i = 0; i < 300; ++i) {
    Obstacle o;
    o.kind = "boulder";
    o.x = rng.uniform(-190, 190);
    o.y = rng.uniform(-190, 190);
    o.size[0] = rng.uniform(0.5, 2.0);
    t.obstacles.push_back(o);
  }
  return t;
}

struct Fixture {
  std::shared_ptr<const TerrainGrid> grid;
  std::unique_ptr<PlanningModel> model;
  RolloutTarget target;
  ModelState start;
  Fixture() {
    auto g = std::make_shared<TerrainGrid>();
    g->build(bench_terrain(), 0.5, 8.0);
    grid = g;
    ModelConfig config;
    model = std::make_unique<PlanningModel>(config, grid);
    start.speed = 5.0;
    target.target = {40, 5};
    target.line_direction = {1, 0};
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

void BM_ModelSteps(benchmark::State& state) {
  Fixture& f = fixture();
  const int threads = static_cast<int>(state.range(0));
  constexpr int kChunk = 128, kHorizon = 45, kChunksPerThread = 16;
  const int chunks = kChunksPerThread * threads;
  Rng rng(1);
  std::vector<float> steer(static_cast<size_t>(kChunk) * kHorizon), throttle(steer.size());
  for (size_t i = 0; i < steer.size(); ++i) {
    steer[i] = static_cast<float>(rng.uniform(-1, 1));
    throttle[i] = static_cast<float>(rng.uniform(-0.2, 1));
  }
  ThreadPool pool(threads, ThreadPool::Caller::works);  // as the planners run it
  std::vector<RolloutBatch> batches(threads);
  float sink = 0;
  for (auto _ : state) {
    auto body = [&](size_t, int worker) {
      RolloutBatch& b = batches[worker];
      b.start(*f.model, f.start, f.target, kChunk);
      for (int t = 0; t < kHorizon; ++t) b.step(steer.data() + t * kChunk, throttle.data() + t * kChunk);
      b.finish();
    };
    if (threads == 1)
      for (int c = 0; c < chunks; ++c) body(c, 0);
    else
      pool.parallel_for(chunks, body);
    // the pool hands chunks out dynamically: a worker may have run none this iteration
    for (const RolloutBatch& b : batches)
      if (b.costs().size() > 0) sink += b.costs()[0];
  }
  benchmark::DoNotOptimize(sink);
  state.SetItemsProcessed(state.iterations() * chunks * kChunk * kHorizon);
}
BENCHMARK(BM_ModelSteps)->Arg(1)->Arg(2)->ArgName("threads")->UseRealTime()->Unit(benchmark::kMillisecond);

template <typename P>
void replan(benchmark::State& state, const char* name, bool policy, int threads) {
  Fixture& f = fixture();
  P planner(name);
  if constexpr (std::is_same_v<P, MppiPlanner>)
    if (policy) planner.set_policy(std::make_shared<PurePursuitPolicy>());
  planner.mutable_parameters().configure({{"threads", threads}}, "bench");
  planner.reset(f.grid, VehicleInfo{}, 7);
  PlanRequest request;
  request.state = f.start;
  request.guidance = {{0, 0}, {200, 0}};
  request.goal = {200, 0};
  double time = 0;
  for (auto _ : state) {
    request.time = time;
    time += 0.2;
    Plan plan = planner.plan(request);
    benchmark::DoNotOptimize(plan.controls.data());
  }
  state.counters["budget"] = static_cast<double>(planner.budget());
  state.counters["samples"] = planner.samples();
  state.SetItemsProcessed(state.iterations() * planner.budget());
}

void BM_Replan_MppiD(benchmark::State& s) { replan<MppiPlanner>(s, "mppi-d", false, 1); }
void BM_Replan_MppiD_2threads(benchmark::State& s) { replan<MppiPlanner>(s, "mppi-d", false, 2); }
void BM_Replan_CemD(benchmark::State& s) { replan<CemPlanner>(s, "cem-d", false, 1); }
void BM_Replan_RlMppiD(benchmark::State& s) { replan<MppiPlanner>(s, "rlmppi-d", true, 1); }
BENCHMARK(BM_Replan_MppiD)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Replan_MppiD_2threads)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Replan_CemD)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Replan_RlMppiD)->UseRealTime()->Unit(benchmark::kMillisecond);

// validation-07: a bundled slopes route (256 m map at 1 m, ridges and hills with too-steep flanks)
const Route& slopes_route() {
  static const Route route = [] {
    const Suite suite = load_suite("validation");
    for (const Route& r : suite.routes)
      if (r.id == "validation-07") return r;
    return suite.routes.front();
  }();
  return route;
}
const Terrain& slopes_terrain() {
  static const Terrain terrain = generate_terrain(slopes_route().terrain);
  return terrain;
}

void BM_GridBuild(benchmark::State& state) {
  const Terrain& terrain = slopes_terrain();
  for (auto _ : state) {
    TerrainGrid grid;
    grid.build(terrain, 0.5, 8.0, state.range(0) != 0);
    benchmark::DoNotOptimize(grid.cells());
  }
}
BENCHMARK(BM_GridBuild)->Arg(0)->Arg(1)->ArgName("steep")->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_CostToGo(benchmark::State& state) {
  TerrainGrid grid;
  grid.build(slopes_terrain(), 0.5, 8.0, true);
  for (auto _ : state) {
    const CostToGo field(grid, slopes_route().goal);
    benchmark::DoNotOptimize(field.at(0, 0));
  }
}
BENCHMARK(BM_CostToGo)->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_Replan_MppiS(benchmark::State& state) {
  SparsePlanner planner;
  planner.mutable_parameters().configure({{"cost_to_go", state.range(0) != 0}}, "bench");
  planner.reset(slopes_terrain(), VehicleInfo{}, 7);
  const Route& route = slopes_route();
  PlanRequest request;
  request.state.x = route.start.x;
  request.state.y = route.start.y;
  request.state.yaw = route.start.yaw;
  request.goal = route.goal;
  request.guidance = route.reference_path;
  planner.plan(request);  // the field is built once per goal, at the first plan
  double time = 0;
  for (auto _ : state) {
    request.time = time += 10.0;
    Plan plan = planner.plan(request);
    benchmark::DoNotOptimize(plan.controls.data());
  }
}
BENCHMARK(BM_Replan_MppiS)->Arg(0)->Arg(1)->ArgName("cost_to_go")->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace offroad
