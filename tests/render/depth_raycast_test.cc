// The ray-cast depth frame (render/depth_raycast.h) against the OSMesa frame it replaces: the
// same picture on small scenes, and stated error bounds on many frames of the bundled suites.
#include "render/depth_raycast.h"

#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "depth_frames.h"
#include "mjcf_fixture.h"
#include "offroad/error.h"
#include "render/renderer.h"

namespace offroad {
namespace {

using test::camera_scene;
using test::depth_difference;
using test::DepthDifference;
using test::load_model;
using test::make_data;

float at(const Image& image, int row, int col) { return image.data[static_cast<size_t>(row) * image.width + col]; }

// The error bounds over the suites' frames, stated in docs/rendering.md.
constexpr double kMedianAbsBound = 0.001;     // metres
constexpr double kP99RelativeBound = 0.03;    // of the OSMesa depth
constexpr double kEdgeShareBound = 0.01;      // share of pixels off by more than 2% + 2 cm
constexpr double kObservedBound = 0.001;      // mean difference in the student's [0, 1] input

void expect_within_bounds(const DepthDifference& d) {
  EXPECT_LE(d.median_abs, kMedianAbsBound);
  EXPECT_LE(d.p99_relative, kP99RelativeBound);
  EXPECT_LE(d.far_relative, kEdgeShareBound);
  EXPECT_LE(d.mean_observed, kObservedBound);
}

bool within_bounds(const DepthDifference& d) {
  return d.median_abs <= kMedianAbsBound && d.p99_relative <= kP99RelativeBound && d.far_relative <= kEdgeShareBound &&
         d.mean_observed <= kObservedBound;
}

std::string describe(const DepthDifference& d) {
  return "median |diff| " + std::to_string(d.median_abs) + " m, p99 |diff| " + std::to_string(d.p99_abs) +
         " m, p99 relative " + std::to_string(d.p99_relative) + ", share off by > 2% + 2 cm " +
         std::to_string(d.far_relative) + ", mean in the student's input " + std::to_string(d.mean_observed) +
         " over " + std::to_string(d.pixels) + " pixels";
}

TEST(DepthRaycast, MatchesTheOpenGlFrameOnTheCameraScene) {
  auto model = load_model(camera_scene());
  auto data = make_data(model.get());
  Renderer renderer(model.get(), 96, 64);
  const DepthRaycaster caster(model.get());
  for (auto [w, h] : {std::pair{64, 64}, std::pair{96, 48}, std::pair{33, 17}}) {
    const Image gl = renderer.depth(data.get(), w, h);
    const Image ray = caster.depth(data.get(), w, h);
    ASSERT_EQ(ray.width, w);
    ASSERT_EQ(ray.height, h);
    ASSERT_EQ(ray.channels, 1);
    ASSERT_EQ(ray.data.size(), static_cast<size_t>(w) * h);
    // the marker box's edges may fall either side of a pixel centre; everything else agrees
    int off = 0;
    for (size_t i = 0; i < ray.data.size(); ++i) off += std::abs(ray.data[i] - gl.data[i]) > 0.01 * gl.data[i];
    EXPECT_LE(off, w * h / 100 + 2) << w << "x" << h;
  }
  // the wall's front face at 7.5 m along the axis, everywhere it is seen
  const Image ray = caster.depth(data.get(), 64, 64);
  EXPECT_NEAR(at(ray, 32, 32), 7.5, 1e-4);
  EXPECT_NEAR(at(ray, 60, 60), 7.5, 1e-4);
  EXPECT_NEAR(at(ray, 16, 16), 4.7, 0.15);
}

TEST(DepthRaycast, SkyIsTheFarPlaneAndGeomsBeyondItAreClipped) {
  // a wall beyond the far plane (zfar 25 x extent 2 = 50 m) and a box in front of it
  auto model = load_model(R"(
<mujoco>
  <statistic extent="2" center="0 0 0"/>
  <visual><map znear="0.01" zfar="25"/></visual>
  <worldbody>
    <camera name="onboard" pos="0 0 0" xyaxes="0 -1 0 0 0 1" fovy="60"/>
    <geom type="box" pos="60 0 0" size="1 30 30" group="0"/>
    <geom type="box" pos="20 0 0" size="1 0.5 0.5" group="0"/>
  </worldbody>
</mujoco>)");
  auto data = make_data(model.get());
  const DepthRaycaster caster(model.get());
  Renderer renderer(model.get(), 32, 32);
  const Image ray = caster.depth(data.get(), 32, 32);
  const Image gl = renderer.depth(data.get(), 32, 32);
  const float far = static_cast<float>(model->vis.map.zfar * model->stat.extent);
  EXPECT_FLOAT_EQ(at(ray, 0, 0), far);
  EXPECT_NEAR(at(gl, 0, 0), far, 1e-3 * far);
  EXPECT_NEAR(at(ray, 16, 16), 19.0, 1e-4);
  EXPECT_NEAR(at(gl, 16, 16), 19.0, 0.02);
}

TEST(DepthRaycast, CullsGeomsAroundTheCameraAsTheFrameDoes) {
  // the camera inside a box sees through it (its faces are all back faces) to the wall
  auto model = load_model(camera_scene(R"(<geom type="box" pos="0 0 0" size="0.5 0.5 0.5" group="0"/>)"));
  auto data = make_data(model.get());
  const DepthRaycaster caster(model.get());
  Renderer renderer(model.get(), 64, 64);
  EXPECT_NEAR(at(caster.depth(data.get(), 64, 64), 32, 32), 7.5, 1e-4);
  EXPECT_NEAR(at(renderer.depth(data.get(), 64, 64), 32, 32), 7.5, 0.15);
}

TEST(DepthRaycast, UnknownCameraAndBadSizeAreInputErrors) {
  auto model = load_model(camera_scene());
  auto data = make_data(model.get());
  const DepthRaycaster caster(model.get());
  try {
    caster.depth(data.get(), 64, 64, "dashcam");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'dashcam'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(caster.depth(data.get(), 0, 64), InputError);
  EXPECT_THROW(caster.depth(data.get(), 64, -1), InputError);
  DepthRaycaster writable(model.get());
  EXPECT_THROW(writable.refresh_heightfield(0), InputError);
}

// Frames of every bundled test category, from poses on its routes, both ways.
struct SuiteFrames {
  std::vector<Image> raycast, opengl;
};

SuiteFrames suite_frames(const std::string& suite, int routes, int poses) {
  SuiteFrames out;
  for (int r = 0; r < routes; ++r) {
    test::RouteWorld rw = test::route_world(suite, r);
    Renderer renderer(rw.world->model(), 64, 64);
    const DepthRaycaster caster(rw.world->model());
    for (int k = 0; k < poses; ++k) {
      test::pose_vehicle(rw, derive_seed(17, {static_cast<uint64_t>(r)}), k);
      out.raycast.push_back(caster.depth(rw.world->data(), 64, 64));
      out.opengl.push_back(renderer.depth(rw.world->data(), 64, 64));
    }
  }
  return out;
}

class DepthRaycastOnSuite : public testing::TestWithParam<std::string> {};

TEST_P(DepthRaycastOnSuite, StaysWithinTheStatedBoundsOfTheOpenGlFrame) {
  const SuiteFrames frames = suite_frames(GetParam(), 2, 16);
  const DepthDifference d = depth_difference(frames.raycast, frames.opengl);
  std::printf("%s: %s\n", GetParam().c_str(), describe(d).c_str());
  expect_within_bounds(d);
  // the frames see something near (terrain within 30 m) and the sky
  size_t near = 0, sky = 0;
  for (const Image& image : frames.opengl)
    for (float v : image.data) {
      near += v < 30.0f;
      sky += v > 499.0f;
    }
  EXPECT_GT(near, d.pixels / 4);
  EXPECT_GT(sky, d.pixels / 20);
}

INSTANTIATE_TEST_SUITE_P(Suites, DepthRaycastOnSuite, testing::Values("slopes", "obstacles", "hybrid"));

// The bounds are tight enough to catch a camera off by one pixel or a wrong far plane.
TEST(DepthRaycast, BoundsCatchAShiftedCameraAndAWrongFarPlane) {
  const SuiteFrames frames = suite_frames("hybrid", 1, 8);
  ASSERT_TRUE(within_bounds(depth_difference(frames.raycast, frames.opengl)))
      << describe(depth_difference(frames.raycast, frames.opengl));
  std::vector<Image> shifted = frames.raycast, up = frames.raycast, near_far = frames.raycast;
  for (size_t f = 0; f < shifted.size(); ++f) {
    const int w = shifted[f].width, h = shifted[f].height;
    for (int row = 0; row < h; ++row)
      for (int col = 0; col < w; ++col) {
        shifted[f].data[static_cast<size_t>(row) * w + col] = at(frames.raycast[f], row, std::max(0, col - 1));
        up[f].data[static_cast<size_t>(row) * w + col] = at(frames.raycast[f], std::max(0, row - 1), col);
      }
    for (float& v : near_far[f].data) v = std::min(v, 250.0f);
  }
  std::printf("shifted one column: %s\n", describe(depth_difference(shifted, frames.opengl)).c_str());
  std::printf("shifted one row: %s\n", describe(depth_difference(up, frames.opengl)).c_str());
  std::printf("far plane at 250 m: %s\n", describe(depth_difference(near_far, frames.opengl)).c_str());
  EXPECT_FALSE(within_bounds(depth_difference(shifted, frames.opengl))) << describe(depth_difference(shifted, frames.opengl));
  EXPECT_FALSE(within_bounds(depth_difference(up, frames.opengl))) << describe(depth_difference(up, frames.opengl));
  EXPECT_FALSE(within_bounds(depth_difference(near_far, frames.opengl))) << describe(depth_difference(near_far, frames.opengl));
}

TEST(DepthRaycast, IsThreadSafe) {
  test::RouteWorld rw = test::route_world("obstacles", 0);
  test::pose_vehicle(rw, 5, 3);
  const DepthRaycaster caster(rw.world->model());
  const Image expected = caster.depth(rw.world->data(), 64, 64);
  std::vector<Image> got(4);
  std::vector<std::thread> threads;
  for (auto& image : got)
    threads.emplace_back([&] { image = caster.depth(rw.world->data(), 64, 64); });
  for (auto& t : threads) t.join();
  for (const Image& image : got) EXPECT_EQ(image.data, expected.data);
}

}  // namespace
}  // namespace offroad
