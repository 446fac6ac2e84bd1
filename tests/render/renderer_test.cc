#include "render/renderer.h"

#include <gtest/gtest.h>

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
