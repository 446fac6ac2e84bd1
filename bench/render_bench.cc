// Rendering speed on a map like the benchmark's: a 257 x 257 rough heightfield for collision
// (group 3), its 129 x 129 visual copy (group 0), a few dozen boulders and a box vehicle.
//
//   LP_NUM_THREADS=0 taskset -c 0 build-render/render_bench
//
// LP_NUM_THREADS=0 makes llvmpipe rasterise in the calling thread, taskset keeps ffmpeg on the
// same core, so the figures are single-core. The CPU column is the whole process's CPU time (it
// includes llvmpipe's worker threads when LP_NUM_THREADS is not 0), items_per_second is per CPU
// second, and on a shared machine the wall-clock Time column is not the one to read. Set OFFROAD_RENDER_SNAPSHOTS=<folder> to also save PNGs
// of each view once, to look at what is being measured.
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/random.h"
#include "render/depth_raycast.h"
#include "render/renderer.h"
#include "render/video.h"

namespace offroad {
namespace {

constexpr double kHalfSize = 128.0;   // metres from the centre to the map edge
constexpr double kElevation = 14.0;   // metres between the lowest and highest terrain sample
constexpr int kBoulders = 36;

// Rolling hills plus small-scale roughness, in metres above the map's lowest point.
double terrain_height(double x, double y) {
  const double hills = 0.5 + 0.22 * std::sin(x / 19.0) * std::cos(y / 27.0) +
                       0.12 * std::sin((x + 2 * y) / 11.0) + 0.06 * std::cos((3 * x - y) / 5.3);
  const double rough = 0.015 * std::sin(x * 1.7 + std::cos(y * 1.3)) * std::cos(y * 2.1);
  return kElevation * std::clamp(hills + rough, 0.0, 1.0);
}

// Where the vehicle is at frame i: a slow loop around the map centre.
void vehicle_pose(int i, double* x, double* y, double* yaw) {
  const double t = 0.02 * i;
  *x = 40.0 * std::cos(t);
  *y = 40.0 * std::sin(t);
  *yaw = t + M_PI / 2;
}

std::string bench_mjcf() {
  Rng rng(derive_seed(2024, {hash_name("render_bench")}));
  std::ostringstream boulders;
  for (int i = 0; i < kBoulders; ++i) {
    const double angle = rng.uniform(0, 2 * M_PI), radius = rng.uniform(20, 70);
    const double x = radius * std::cos(angle), y = radius * std::sin(angle);
    const double size = rng.uniform(0.5, 1.6);
    boulders << "<geom type=\"ellipsoid\" group=\"0\" material=\"rock\" pos=\"" << x << " " << y << " "
             << terrain_height(x, y) + 0.3 * size << "\" size=\"" << size << " " << 0.8 * size << " "
             << 0.6 * size << "\" euler=\"0 0 " << rng.uniform(0, 180) << "\"/>\n";
  }
  std::ostringstream xml;
  xml << R"(<mujoco>
  <visual>
    <global offwidth="1280" offheight="720"/>
    <quality shadowsize="4096"/>
    <map znear="0.002" zfar="3"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.4 0.4 0.4"/>
  </visual>
  <asset>
    <hfield name="terrain_collision" nrow="257" ncol="257" size=")" << kHalfSize << " " << kHalfSize << " " << kElevation << R"( 1"/>
    <hfield name="terrain_visual" nrow="129" ncol="129" size=")" << kHalfSize << " " << kHalfSize << " " << kElevation << R"( 1"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.5 0.68 0.9" rgb2="0.92 0.94 0.97" width="256" height="256"/>
    <texture name="dirt" type="2d" builtin="checker" rgb1="0.62 0.56 0.42" rgb2="0.56 0.51 0.38" width="256" height="256" mark="random" random="0.08" markrgb="0.45 0.42 0.32"/>
    <material name="ground" texture="dirt" texrepeat="64 64" specular="0.05" shininess="0.05"/>
    <material name="rock" rgba="0.55 0.53 0.5 1"/>
    <material name="paint" rgba="0.8 0.22 0.12 1" specular="0.5"/>
    <material name="tyre" rgba="0.08 0.08 0.08 1"/>
  </asset>
  <worldbody>
    <light directional="true" pos="0 0 60" dir="0.35 0.25 -1" castshadow="true" diffuse="0.7 0.7 0.7"/>
    <geom name="terrain_collision" type="hfield" hfield="terrain_collision" group="3"/>
    <geom name="terrain_visual" type="hfield" hfield="terrain_visual" material="ground" group="0"/>
)" << boulders.str() << R"(
    <body name="chassis" mocap="true">
      <geom type="box" size="2.2 1.0 0.45" pos="0 0 0.2" material="paint" group="2"/>
      <geom type="box" size="1.0 0.9 0.4" pos="-0.3 0 0.95" material="paint" group="2"/>
      <geom type="cylinder" size="0.45 0.2" pos="1.5 1.05 -0.2" euler="90 0 0" material="tyre" group="2"/>
      <geom type="cylinder" size="0.45 0.2" pos="1.5 -1.05 -0.2" euler="90 0 0" material="tyre" group="2"/>
      <geom type="cylinder" size="0.45 0.2" pos="-1.5 1.05 -0.2" euler="90 0 0" material="tyre" group="2"/>
      <geom type="cylinder" size="0.45 0.2" pos="-1.5 -1.05 -0.2" euler="90 0 0" material="tyre" group="2"/>
      <camera name="onboard" pos="0.6 0 1.5" xyaxes="0 -1 0 0.25 0 1" fovy="75"/>
    </body>
  </worldbody>
</mujoco>)";
  return xml.str();
}

void fill_hfield(mjModel* m, int id) {
  const int rows = m->hfield_nrow[id], cols = m->hfield_ncol[id];
  float* data = m->hfield_data + m->hfield_adr[id];
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const double x = -kHalfSize + 2 * kHalfSize * c / (cols - 1);
      const double y = -kHalfSize + 2 * kHalfSize * r / (rows - 1);
      data[r * cols + c] = static_cast<float>(terrain_height(x, y) / kElevation);  // MuJoCo wants [0, 1]
    }
}

struct BenchWorld {
  mjModel* model = nullptr;
  mjData* data = nullptr;

  BenchWorld() {
    const std::string xml = bench_mjcf();
    auto vfs = std::make_unique<mjVFS>();
    mj_defaultVFS(vfs.get());
    mj_makeEmptyFileVFS(vfs.get(), "bench.xml", static_cast<int>(xml.size()));
    std::memcpy(vfs->filedata[mj_findFileVFS(vfs.get(), "bench.xml")], xml.data(), xml.size());
    char error[1000] = "";
    model = mj_loadXML("bench.xml", vfs.get(), error, sizeof error);
    mj_deleteVFS(vfs.get());
    if (!model) throw std::runtime_error(std::string("bench model: ") + error);
    for (int id = 0; id < model->nhfield; ++id) fill_hfield(model, id);
    data = mj_makeData(model);
    place(0);
  }
  ~BenchWorld() {
    mj_deleteData(data);
    mj_deleteModel(model);
  }
  void place(int i) {
    double x, y, yaw;
    vehicle_pose(i, &x, &y, &yaw);
    data->time = 0.1 * i;
    data->mocap_pos[0] = x;
    data->mocap_pos[1] = y;
    data->mocap_pos[2] = terrain_height(x, y) + 1.0;
    data->mocap_quat[0] = std::cos(yaw / 2);
    data->mocap_quat[1] = data->mocap_quat[2] = 0;
    data->mocap_quat[3] = std::sin(yaw / 2);
    mj_kinematics(model, data);
    mj_camlight(model, data);  // cameras and lights follow the bodies
  }
};

BenchWorld& world() {
  static BenchWorld w;
  return w;
}

// Saves one PNG per view when OFFROAD_RENDER_SNAPSHOTS names a folder.
void save_snapshots(Renderer& renderer, BenchWorld& w) {
  const char* folder = std::getenv("OFFROAD_RENDER_SNAPSHOTS");
  if (!folder || !*folder) return;
  static bool done = false;
  if (done) return;
  done = true;
  std::filesystem::create_directories(folder);
  const std::filesystem::path dir(folder);
  w.place(30);
  for (const char* view : {"chase", "top", "onboard"})
    cv::imwrite((dir / (std::string(view) + ".png")).string(), renderer.frame(w.data, 640, 360, view));
  const Image depth = renderer.depth(w.data, 64, 64);
  cv::Mat hud = renderer.frame(w.data, 640, 360, "chase");
  draw_inset(hud, image_to_bgr(depth, 40.0), 0.25);
  HudInfo info{12.3, 6.4, 0.35, 0.6, 0.42, "tadpo-student", "hybrid-07 (obstacles)", ""};
  draw_hud(hud, info);
  cv::imwrite((dir / "chase_hud.png").string(), hud);
  info.outcome = "success";
  cv::Mat done_frame = renderer.frame(w.data, 640, 360, "chase");
  draw_inset(done_frame, renderer.frame(w.data, 320, 180, "onboard"));
  draw_hud(done_frame, info);
  cv::imwrite((dir / "chase_outcome.png").string(), done_frame);
  cv::Mat big;
  cv::resize(image_to_bgr(depth, 40.0), big, cv::Size(256, 256), 0, 0, cv::INTER_NEAREST);
  cv::imwrite((dir / "depth64.png").string(), big);
}

// Times one 64 x 64 depth frame per iteration from `depth(data)`, the vehicle moving along its loop.
template <class Depth>
void time_depth_frames(benchmark::State& state, BenchWorld& w, Depth&& depth) {
  int i = 0;
  for (auto _ : state) {
    w.place(i++);
    Image image = depth(w.data);
    benchmark::DoNotOptimize(image.data.data());
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_Depth64(benchmark::State& state) {
  BenchWorld& w = world();
  Renderer renderer(w.model, 640, 360);
  save_snapshots(renderer, w);
  state.SetLabel(render_backend());
  time_depth_frames(state, w, [&](const mjData* data) { return renderer.depth(data, 64, 64); });
}
BENCHMARK(BM_Depth64)->Unit(benchmark::kMillisecond)->MinTime(2.0)->MeasureProcessCPUTime();

// The same frames by CPU ray casting (render/depth_raycast.h), which replaces BM_Depth64 as the
// observations' depth source; one thread, no GL.
void BM_Depth64Raycast(benchmark::State& state) {
  BenchWorld& w = world();
  const DepthRaycaster caster(w.model);
  time_depth_frames(state, w, [&](const mjData* data) { return caster.depth(data, 64, 64); });
}
BENCHMARK(BM_Depth64Raycast)->Unit(benchmark::kMillisecond)->MinTime(2.0)->MeasureProcessCPUTime();

void BM_Rgb64(benchmark::State& state) {
  BenchWorld& w = world();
  Renderer renderer(w.model, 64, 64);
  int i = 0;
  for (auto _ : state) {
    w.place(i++);
    Image rgb = renderer.rgb(w.data, 64, 64);
    benchmark::DoNotOptimize(rgb.data.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Rgb64)->Unit(benchmark::kMillisecond)->MinTime(2.0)->MeasureProcessCPUTime();

void BM_ChaseFrame640(benchmark::State& state) {
  BenchWorld& w = world();
  Renderer renderer(w.model, 640, 360);
  int i = 0;
  for (auto _ : state) {
    w.place(i++);
    cv::Mat frame = renderer.frame(w.data, 640, 360, "chase");
    benchmark::DoNotOptimize(frame.data);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ChaseFrame640)->Unit(benchmark::kMillisecond)->MinTime(2.0)->MeasureProcessCPUTime();

double children_cpu_seconds() {
  rusage usage{};
  getrusage(RUSAGE_CHILDREN, &usage);
  return usage.ru_utime.tv_sec + usage.ru_stime.tv_sec + 1e-6 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

// A whole video frame as the harness makes it: chase view, onboard depth inset, HUD, H.264 encoding.
// The encoder is a child process whose CPU time the benchmark's CPU column does not include; it is
// reported as encoder_ms (per frame), so the single-core cost of a frame is CPU + encoder_ms.
void BM_ChaseVideo640(benchmark::State& state) {
  const double encoder_before = children_cpu_seconds();
  BenchWorld& w = world();
  Renderer renderer(w.model, 640, 360);
  const std::filesystem::path file = std::filesystem::temp_directory_path() / "offroad_render_bench.mp4";
  int i = 0;
  {
    VideoWriter writer(file, 640, 360, 20.0);
    for (auto _ : state) {
      w.place(i);
      cv::Mat frame = renderer.frame(w.data, 640, 360, "chase");
      draw_inset(frame, image_to_bgr(renderer.depth(w.data, 64, 64), 40.0), 0.25);
      HudInfo info{w.data->time, 6.0, std::sin(0.1 * i), 0.5, (i % 500) / 500.0, "tadpo-student",
                   "hybrid-07", ""};
      draw_hud(frame, info);
      writer.write(frame);
      ++i;
    }
    writer.close();  // the encoder's tail is part of the cost
  }
  std::filesystem::remove(file);
  state.SetItemsProcessed(state.iterations());
  state.counters["encoder_ms"] = 1e3 * (children_cpu_seconds() - encoder_before) / state.iterations();
}
BENCHMARK(BM_ChaseVideo640)->Unit(benchmark::kMillisecond)->MinTime(3.0)->MeasureProcessCPUTime();

}  // namespace
}  // namespace offroad
