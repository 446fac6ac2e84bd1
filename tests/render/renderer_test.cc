#include "render/renderer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "offroad/error.h"
#include "mjcf_fixture.h"

namespace offroad {
namespace {

using test::camera_scene;
using test::load_model;
using test::make_data;

float at(const Image& image, int row, int col, int channel = 0) {
  return image.data[(static_cast<size_t>(row) * image.width + col) * image.channels + channel];
}

void move_wall(const mjModel* m, mjData* d, double front_x) {
  d->mocap_pos[0] = front_x + 0.1;  // the wall is 0.2 m thick
  mj_forward(m, d);
}

TEST(Renderer, DepthReadsWallDistanceAlongTheOpticalAxis) {
  auto model = load_model(camera_scene());
  auto data = make_data(model.get());
  Renderer renderer(model.get(), 64, 64);

  const Image near = renderer.depth(data.get(), 64, 64);
  ASSERT_EQ(near.width, 64);
  ASSERT_EQ(near.height, 64);
  ASSERT_EQ(near.channels, 1);
  ASSERT_EQ(near.data.size(), 64u * 64u);
  // the centre pixels see the wall, not the group-2 vehicle sphere at 1 m or the group-3 one at 2 m
  for (int row = 30; row <= 33; ++row)
    for (int col = 30; col <= 33; ++col) EXPECT_NEAR(at(near, row, col), 7.5, 0.02 * 7.5);
  // a plane facing the camera has the same optical-axis depth everywhere, even off-centre
  EXPECT_NEAR(at(near, 60, 60), 7.5, 0.02 * 7.5);

  move_wall(model.get(), data.get(), 15.0);
  const Image far = renderer.depth(data.get(), 64, 64);
  EXPECT_NEAR(at(far, 32, 32), 15.0, 0.02 * 15.0);
  EXPECT_GT(at(far, 32, 32), at(near, 32, 32) + 5.0);
}

TEST(Renderer, ImageRowsRunTopDownAndColumnsLeftToRight) {
  auto model = load_model(camera_scene());
  auto data = make_data(model.get());
  Renderer renderer(model.get(), 64, 64);
  const Image depth = renderer.depth(data.get(), 64, 64);
  // the marker is 5 m ahead, 1.4 m left of and 1.4 m above the axis: with fovy 60 its centre
  // projects to about row 16, column 16
  EXPECT_NEAR(at(depth, 16, 16), 4.7, 0.15);
  // its mirror images in the other quadrants see the wall
  EXPECT_NEAR(at(depth, 16, 47), 7.5, 0.15);
  EXPECT_NEAR(at(depth, 47, 16), 7.5, 0.15);
  EXPECT_NEAR(at(depth, 47, 47), 7.5, 0.15);
}

TEST(Renderer, NonSquareDepthKeepsGeometry) {
  auto model = load_model(camera_scene());
  auto data = make_data(model.get());
  Renderer renderer(model.get(), 128, 64);
  const Image depth = renderer.depth(data.get(), 96, 48);
  ASSERT_EQ(depth.width, 96);
  ASSERT_EQ(depth.height, 48);
  EXPECT_NEAR(at(depth, 24, 48), 7.5, 0.15);
  // fovy is vertical: the marker sits at a quarter of the height and 12 px left of the centre
  EXPECT_NEAR(at(depth, 12, 36), 4.7, 0.15);
}

TEST(Renderer, RgbShowsTheRedMarkerWhereExpected) {
  auto model = load_model(camera_scene());
  auto data = make_data(model.get());
  Renderer renderer(model.get(), 64, 64);
  const Image rgb = renderer.rgb(data.get(), 64, 64);
  ASSERT_EQ(rgb.channels, 3);
  ASSERT_EQ(rgb.data.size(), 64u * 64u * 3u);
  const float r = at(rgb, 16, 16, 0), g = at(rgb, 16, 16, 1), b = at(rgb, 16, 16, 2);
  EXPECT_GT(r, 0.3f);
  EXPECT_LT(g, 0.25f * r);
  EXPECT_LT(b, 0.25f * r);
  // the centre is the grey wall: neither the blue group-2 nor the green group-3 sphere is drawn
  const float cr = at(rgb, 32, 32, 0), cg = at(rgb, 32, 32, 1), cb = at(rgb, 32, 32, 2);
  EXPECT_GT(cr, 0.1f);
  EXPECT_NEAR(cg, cr, 0.05f);
  EXPECT_NEAR(cb, cr, 0.05f);
  for (float v : rgb.data) {
    EXPECT_GE(v, 0.0f);
    EXPECT_LE(v, 1.0f);
  }
}

TEST(Renderer, MissingCameraIsAnInputErrorNamingIt) {
  auto model = load_model(R"(<mujoco><worldbody><geom type="plane" size="5 5 0.1"/></worldbody></mujoco>)");
  auto data = make_data(model.get());
  Renderer renderer(model.get(), 64, 64);
  try {
    renderer.depth(data.get(), 64, 64);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'onboard'"), std::string::npos) << e.what();
  }
  try {
    renderer.frame(data.get(), 64, 64, "dashcam");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'dashcam'"), std::string::npos) << e.what();
  }
  // the video views follow the chassis, which this model lacks
  try {
    renderer.frame(data.get(), 64, 64, "chase");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'chassis'"), std::string::npos) << e.what();
  }
}

TEST(Renderer, SizeBeyondTheMaximumIsAnInputError) {
  auto model = load_model(camera_scene());
  auto data = make_data(model.get());
  Renderer renderer(model.get(), 64, 64);
  EXPECT_THROW(renderer.depth(data.get(), 65, 64), InputError);
  EXPECT_THROW(renderer.rgb(data.get(), 0, 64), InputError);
  EXPECT_THROW(Renderer(model.get(), 0, 10), InputError);
}

TEST(Renderer, SeveralModelsOnOneThreadDoNotInterfere) {
  // a second model whose wall is nearer and whose marker is elsewhere: interleaving renders must
  // give each renderer its own model's image
  auto model_a = load_model(camera_scene());
  auto model_b = load_model(camera_scene(R"(<geom type="box" pos="3 -1 -1" size="0.4 0.4 0.4" group="0"/>)"));
  auto data_a = make_data(model_a.get());
  auto data_b = make_data(model_b.get());
  move_wall(model_b.get(), data_b.get(), 6.0);

  Renderer a(model_a.get(), 64, 64);
  const Image a_alone = a.depth(data_a.get(), 64, 64);
  Renderer b(model_b.get(), 64, 64);
  const Image b_first = b.depth(data_b.get(), 64, 64);
  const Image a_again = a.depth(data_a.get(), 64, 64);
  const Image b_again = b.depth(data_b.get(), 64, 64);
  EXPECT_EQ(a_alone.data, a_again.data);
  EXPECT_EQ(b_first.data, b_again.data);
  EXPECT_NEAR(at(b_again, 32, 32), 6.0, 0.1);
  EXPECT_NEAR(at(b_again, 47, 47), 2.6, 0.2);   // the extra box, lower right
  EXPECT_NEAR(at(a_again, 47, 47), 7.5, 0.15);
}

TEST(Renderer, TwoThreadsRenderConcurrentlyLikeSequentially) {
  auto model = load_model(camera_scene());
  constexpr int kFrames = 40;
  // each thread has its own data (wall distance) and renderer on the shared, read-only model
  auto render_sequence = [&](double wall, std::vector<Image>* out) {
    auto data = make_data(model.get());
    move_wall(model.get(), data.get(), wall);
    Renderer renderer(model.get(), 64, 64);
    for (int i = 0; i < kFrames; ++i) {
      data->mocap_pos[1] = 0.05 * i;  // slide the wall sideways: every frame differs at the edges
      mj_forward(model.get(), data.get());
      out->push_back(i % 2 ? renderer.rgb(data.get(), 48, 48) : renderer.depth(data.get(), 64, 64));
    }
  };
  std::vector<Image> seq_a, seq_b;
  render_sequence(7.5, &seq_a);
  render_sequence(12.0, &seq_b);

  std::vector<Image> par_a, par_b;
  std::thread ta(render_sequence, 7.5, &par_a);
  std::thread tb(render_sequence, 12.0, &par_b);
  ta.join();
  tb.join();
  ASSERT_EQ(par_a.size(), seq_a.size());
  ASSERT_EQ(par_b.size(), seq_b.size());
  for (int i = 0; i < kFrames; ++i) {
    EXPECT_EQ(par_a[i].data, seq_a[i].data) << "frame " << i;
    EXPECT_EQ(par_b[i].data, seq_b[i].data) << "frame " << i;
  }
  EXPECT_NEAR(at(par_b[0], 32, 32), 12.0, 0.24);
}

TEST(Renderer, HeightfieldChangesShowAfterRefresh) {
  // a camera 10 m above a flat heightfield looking straight down
  auto model = load_model(R"(
<mujoco>
  <asset><hfield name="ground" nrow="9" ncol="9" size="20 20 4 0.5"/></asset>
  <worldbody>
    <geom type="hfield" hfield="ground" group="0"/>
    <camera name="onboard" pos="0 0 10" xyaxes="1 0 0 0 1 0" fovy="40"/>
  </worldbody>
</mujoco>)");
  auto data = make_data(model.get());
  Renderer renderer(model.get(), 32, 32);
  const Image flat = renderer.depth(data.get(), 32, 32);
  EXPECT_NEAR(at(flat, 16, 16), 10.0, 0.2);
  // raise the whole field to its full elevation (4 m): 6 m to go
  for (int i = 0; i < model->hfield_nrow[0] * model->hfield_ncol[0]; ++i) model->hfield_data[i] = 1.0f;
  EXPECT_NEAR(at(renderer.depth(data.get(), 32, 32), 16, 16), 10.0, 0.2) << "uploaded once";
  renderer.refresh_heightfield(0);
  EXPECT_NEAR(at(renderer.depth(data.get(), 32, 32), 16, 16), 6.0, 0.15);
  EXPECT_THROW(renderer.refresh_heightfield(1), InputError);
}

// A terrain like a World's: a coarse visual heightfield in group 0 and a fine collision heightfield in
// group 3 that is a 3 m plateau (it would hide the visual one if it were drawn), seen from a camera
// 4 m up looking 25 degrees down along +x.
constexpr const char* kTerrainScene = R"(
<mujoco>
  <asset>
    <hfield name="terrain_collision" nrow="129" ncol="129" size="10 10 3 0.5"/>
    <hfield name="terrain_visual" nrow="33" ncol="33" size="10 10 3 0.5"/>
  </asset>
  <worldbody>
    <body name="collision_terrain">
      <geom type="hfield" hfield="terrain_collision" group="3" contype="0" conaffinity="0"/>
    </body>
    <geom type="hfield" hfield="terrain_visual" group="0" contype="0" conaffinity="0"/>
    <camera name="onboard" pos="-9 0 4" xyaxes="0 -1 0 0.42261826 0 0.90630779" fovy="60"/>
  </worldbody>
</mujoco>)";

// Rolling ground of amplitude `bump` (in the field's normalised [0, 1] elevation) in the visual
// heightfield; the collision heightfield is all at its top.
void shape_terrain(mjModel* m, double bump) {
  for (int i = 0; i < m->hfield_nrow[0] * m->hfield_ncol[0]; ++i) m->hfield_data[m->hfield_adr[0] + i] = 1.0f;
  const int n = m->hfield_nrow[1];
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c)
      m->hfield_data[m->hfield_adr[1] + r * n + c] =
          static_cast<float>(0.3 + bump * std::sin(0.5 * c) * std::cos(0.3 * r));
}

// Compares `depth` with the optical-axis distance mj_ray finds to the visual terrain through each
// pixel's centre (mj_ray tests heightfields whatever their group: the collision one is excluded by
// its body). A pixel agrees when both miss (the image reading beyond 30 m) or both hit within
// 3% (the renderer and mj_ray split grid cells into triangles their own way).
struct RayComparison {
  double agreeing = 0;  ///< fraction of all pixels
  double hitting = 0;   ///< fraction whose ray hits the terrain
};
RayComparison compare_with_rays(const mjModel* m, const mjData* d, const Image& depth) {
  const int cam = mj_name2id(m, mjOBJ_CAMERA, "onboard");
  const double t = std::tan(0.5 * m->cam_fovy[cam] * M_PI / 180.0);
  const mjtNum* R = d->cam_xmat + 9 * cam;
  const mjtByte groups[mjNGROUP] = {1, 0, 0, 0, 0, 0};
  const int collision_body = mj_name2id(m, mjOBJ_BODY, "collision_terrain");
  int agree = 0, hit = 0;
  for (int row = 0; row < depth.height; ++row) {
    for (int col = 0; col < depth.width; ++col) {
      // camera frame: x right, y up, looking along -z; with a unit z component mj_ray's distance is
      // the optical-axis depth
      const double xc = (2.0 * (col + 0.5) / depth.width - 1.0) * t * depth.width / depth.height;
      const double yc = (1.0 - 2.0 * (row + 0.5) / depth.height) * t;
      mjtNum vec[3];
      for (int k = 0; k < 3; ++k) vec[k] = R[3 * k] * xc + R[3 * k + 1] * yc - R[3 * k + 2];
      int geom = -1;
      const double ray = mj_ray(m, d, d->cam_xpos + 3 * cam, vec, groups, 1, collision_body, &geom);
      const double pixel = at(depth, row, col);
      hit += ray >= 0;
      agree += ray < 0 ? pixel > 30.0 : std::abs(pixel - ray) < 0.03 * ray;
    }
  }
  const double n = static_cast<double>(depth.width) * depth.height;
  return {agree / n, hit / n};
}

TEST(Renderer, HeightfieldTerrainDepthMatchesRayCasts) {
  // the collision heightfield is uploaded as a stand-in: the image must still be the visual terrain
  auto model = load_model(kTerrainScene);
  shape_terrain(model.get(), 0.25);
  auto data = make_data(model.get());
  Renderer renderer(model.get(), 64, 64);
  const Image depth = renderer.depth(data.get(), 64, 64);
  const RayComparison rays = compare_with_rays(model.get(), data.get(), depth);
  EXPECT_GT(rays.hitting, 0.5);
  EXPECT_GT(rays.agreeing, 0.97);  // only pixels at the far edge's silhouette may differ
  EXPECT_LT(at(depth, 63, 32), 4.0);  // the bottom rows see ground a few metres ahead
}

TEST(Renderer, RenderersShareGlObjectsOnlyForEqualModels) {
  // Renderers on this thread reuse the GL objects of an equal model rendered before; a model with
  // other terrain, or one whose heightfield was refreshed, must never get another's images.
  auto first = load_model(kTerrainScene);
  auto twin = load_model(kTerrainScene);
  auto other = load_model(kTerrainScene);
  shape_terrain(first.get(), 0.25);
  shape_terrain(twin.get(), 0.25);
  shape_terrain(other.get(), -0.2);
  auto data = make_data(first.get());
  Renderer a(first.get(), 64, 64);
  const Image a_depth = a.depth(data.get(), 64, 64);
  {
    Renderer b(twin.get(), 64, 64);
    EXPECT_EQ(b.depth(data.get(), 64, 64).data, a_depth.data);
  }
  Renderer c(other.get(), 64, 64);
  const Image c_depth = c.depth(data.get(), 64, 64);
  EXPECT_NE(c_depth.data, a_depth.data);
  EXPECT_GT(compare_with_rays(other.get(), data.get(), c_depth).agreeing, 0.97);

  // refreshing a's heightfield changes a's images only, not those of a Renderer on its twin
  Renderer b(twin.get(), 64, 64);
  shape_terrain(first.get(), -0.2);
  a.refresh_heightfield(1);
  EXPECT_EQ(a.depth(data.get(), 64, 64).data, c_depth.data);
  EXPECT_EQ(b.depth(data.get(), 64, 64).data, a_depth.data);
  // and a new Renderer on the changed model shows the change
  Renderer a2(first.get(), 64, 64);
  EXPECT_EQ(a2.depth(data.get(), 64, 64).data, c_depth.data);
}

TEST(Renderer, ChaseAndTopViewsCentreTheChassis) {
  auto model = load_model(test::vehicle_scene());
  auto data = make_data(model.get());
  Renderer renderer(model.get(), 320, 180);
  for (const char* view : {"chase", "top", "onboard"}) {
    const cv::Mat frame = renderer.frame(data.get(), 320, 180, view);
    ASSERT_EQ(frame.type(), CV_8UC3) << view;
    ASSERT_EQ(frame.cols, 320);
    ASSERT_EQ(frame.rows, 180);
    if (std::string(view) == "onboard") continue;  // mounted on the chassis, it cannot see it
    // the blue chassis (group 2, drawn in video) is near the image centre; BGR order
    const cv::Vec3b centre = frame.at<cv::Vec3b>(90, 160);
    EXPECT_GT(centre[0], centre[2] + 40) << view;
    EXPECT_GT(centre[0], centre[1]) << view;
  }
}

TEST(Renderer, ChaseCameraFollowsTheHeadingSmoothly) {
  auto model = load_model(test::vehicle_scene());
  auto data = make_data(model.get());
  Renderer renderer(model.get(), 160, 96);
  const cv::Mat before = renderer.frame(data.get(), 160, 96, "chase");
  // turn the chassis by 90 degrees: 0.05 s later the camera has turned only part of the way, after
  // many seconds it sits behind again and the view matches the original one re-centred
  const double half = M_PI / 4;
  data->mocap_quat[0] = std::cos(half);
  data->mocap_quat[3] = std::sin(half);
  data->time = 0.05;
  mj_forward(model.get(), data.get());
  const cv::Mat turning = renderer.frame(data.get(), 160, 96, "chase");
  for (int i = 1; i <= 60; ++i) {
    data->time = 0.05 + 0.1 * i;
    renderer.frame(data.get(), 160, 96, "chase");
  }
  const cv::Mat settled = renderer.frame(data.get(), 160, 96, "chase");
  // behind the vehicle both when settled before and after the turn: the chassis's rear face fills
  // the centre and looks the same; mid-turn its side shows and the frame differs more
  auto difference = [](const cv::Mat& x, const cv::Mat& y) { return cv::norm(x, y, cv::NORM_L1) / x.total(); };
  const cv::Rect centre(60, 30, 40, 36);
  EXPECT_LT(difference(before(centre), settled(centre)), difference(before(centre), turning(centre)));
}

}  // namespace
}  // namespace offroad
