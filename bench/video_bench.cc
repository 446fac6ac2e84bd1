// Episode video speed: frames per second of `offroad render` at 640 x 360, everything included
// (physics, the controller, the chase view with plan markers, the depth inset, the HUD, and H.264
// encoding by the ffmpeg child process).
//
//   LP_NUM_THREADS=0 taskset -c 0 build/video_bench
//
// taskset pins the process and the ffmpeg child it spawns to one core, LP_NUM_THREADS=0 keeps
// llvmpipe rasterising in the calling thread, so the figure is single-core. Counted are the rendered
// frames (one per decision; the held ending is not counted but its time is), and the setup (terrain
// generation, model compilation) is included. `frames_per_cpu_s` divides them by the CPU time of
// this process and its ffmpeg children: the single-core rate even on a machine shared with other
// work, where the wall-clock items_per_second is lower.
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "harness/video_episode.h"
#include "offroad/registry.h"
#include "scenario/suite.h"

namespace offroad {
namespace {

// CPU seconds used so far by this process and by its children that have exited.
double cpu_seconds() {
  auto seconds = [](const rusage& u) {
    return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
  };
  rusage self{}, children{};
  getrusage(RUSAGE_SELF, &self);
  getrusage(RUSAGE_CHILDREN, &children);
  return seconds(self) + seconds(children);
}

// One render of 15 s of simulated driving on hybrid route 0 per iteration.
void render_clip(benchmark::State& state, const std::string& controller, const std::string& view,
                 const std::string& inset = "auto") {
  setenv("LP_NUM_THREADS", "0", 0);
  const Suite suite = load_suite("hybrid");
  VideoConfig config;
  config.controller = controller;
  config.suite = suite.name;
  config.route = suite.routes.at(0);
  config.route.time_limit_s = 15.0;
  config.style.view = view;
  config.style.inset = inset;
  config.out = std::filesystem::temp_directory_path() / ("offroad_video_bench_" + view + ".mp4");
  int64_t frames = 0;
  const double cpu_start = cpu_seconds();
  for (auto _ : state) {
    const EpisodeRecord record = render_episode_video(config, default_registry());
    frames += record.decisions;
  }
  const double cpu = cpu_seconds() - cpu_start;
  std::filesystem::remove(config.out);
  state.SetItemsProcessed(frames);
  state.counters["frames_per_cpu_s"] = cpu > 0 ? frames / cpu : 0.0;
  state.SetLabel(controller + ", " + view + ", inset " + inset + ", 640x360");
}

void BM_EpisodeVideo_PidChase(benchmark::State& state) { render_clip(state, "pid", "chase"); }
void BM_EpisodeVideo_PidChaseDepthInset(benchmark::State& state) { render_clip(state, "pid", "chase", "depth"); }
void BM_EpisodeVideo_PidTop(benchmark::State& state) { render_clip(state, "pid", "top"); }
void BM_EpisodeVideo_PidOnboard(benchmark::State& state) { render_clip(state, "pid", "onboard"); }
BENCHMARK(BM_EpisodeVideo_PidChase)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
BENCHMARK(BM_EpisodeVideo_PidChaseDepthInset)->Unit(benchmark::kMillisecond)->Iterations(2)->UseRealTime();
BENCHMARK(BM_EpisodeVideo_PidTop)->Unit(benchmark::kMillisecond)->Iterations(2)->UseRealTime();
BENCHMARK(BM_EpisodeVideo_PidOnboard)->Unit(benchmark::kMillisecond)->Iterations(2)->UseRealTime();

}  // namespace
}  // namespace offroad
