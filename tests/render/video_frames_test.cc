// What the video frames show, measured on the pictures of a World: how much of the onboard view the
// car's own body takes, whether the outcome banner hides the car, whether relief reads in the top
// view, which plan markers are drawn and how large they look, and the HUD's completion.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>

#include <mujoco/mujoco.h>
#include <opencv2/imgproc.hpp>

#include "harness/episode.h"
#include "harness/video_episode.h"
#include "offroad/registry.h"
#include "render/renderer.h"
#include "render/video.h"
#include "sim/world.h"

namespace offroad {
namespace {

// A 1 m grid of `n` x `n` cells centred on the origin; the ground is flat but for a ditch running
// north-south at x = `ditch_x`, `ditch_depth` deep and `ditch_width` wide with smooth walls.
std::shared_ptr<Terrain> ground(double ditch_depth = 0, double ditch_x = 15, double ditch_width = 4, int n = 161) {
  auto terrain = std::make_shared<Terrain>();
  Heightmap& h = terrain->heightmap;
  h.nx = h.ny = n;
  h.cell = 1.0;
  h.x0 = h.y0 = -0.5 * (n - 1);
  h.z.assign(static_cast<size_t>(n) * n, 0.0f);
  for (int iy = 0; iy < n; ++iy)
    for (int ix = 0; ix < n; ++ix) {
      const double across = std::abs(h.x0 + ix - ditch_x) / (0.5 * ditch_width);
      if (across < 1) h.at(ix, iy) = static_cast<float>(-ditch_depth * 0.5 * (1 + std::cos(M_PI * across)));
    }
  return terrain;
}

// East from the origin to x = `length`.
Route route_east(double length, double time_limit = 60.0) {
  Route r;
  r.id = "east";
  r.category = "test";
  r.start = {0, 0, 0};
  r.goal = {length, 0};
  r.goal_radius = 3.0;
  r.time_limit_s = time_limit;
  for (int i = 0; i <= 10; ++i) r.reference_path.push_back({length * i / 10.0, 0.0});
  return r;
}

struct ModelCopyDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};

// The pixels of `view` in which the vehicle is seen: the frame with the vehicle's geoms (group 2)
// against the frame of a copy of the model in which they are collision-only (group 3, never drawn).
cv::Mat vehicle_pixels(const World& world, const std::string& view, int width, int height) {
  std::unique_ptr<mjModel, ModelCopyDeleter> hidden(mj_copyModel(nullptr, world.model()));
  for (int g = 0; g < hidden->ngeom; ++g)
    if (hidden->geom_group[g] == 2) hidden->geom_group[g] = 3;
  Renderer shown_renderer(world.model(), width, height);
  Renderer hidden_renderer(hidden.get(), width, height);
  const cv::Mat shown = shown_renderer.frame(world.data(), width, height, view);
  const cv::Mat without = hidden_renderer.frame(world.data(), width, height, view);
  cv::Mat difference, mask;
  cv::absdiff(shown, without, difference);
  cv::cvtColor(difference, difference, cv::COLOR_BGR2GRAY);
  cv::threshold(difference, mask, 12, 255, cv::THRESH_BINARY);
  return mask;
}

double fraction(const cv::Mat& mask) { return static_cast<double>(cv::countNonZero(mask)) / mask.total(); }

TEST(VideoFrames, OnboardViewShowsAtMostAThinEdgeOfTheCar) {
  World world(route_east(60), ground());
  world.reset(0);
  const cv::Mat car = vehicle_pixels(world, "onboard", 320, 180);
  EXPECT_LT(fraction(car), 0.03) << "the car's body covers " << 100 * fraction(car) << "% of the onboard view";
  // the chase view still shows the car (the measure sees it)
  EXPECT_GT(fraction(vehicle_pixels(world, "chase", 320, 180)), 0.02);
}

TEST(VideoFrames, OutcomeBannerHidesNoPartOfTheCar) {
  World world(route_east(60), ground());
  world.reset(0);
  for (const std::string view : {"chase", "top"}) {
    for (const auto& [width, height] : {std::pair{640, 360}, std::pair{1280, 720}, std::pair{192, 108}}) {
      const cv::Mat car = vehicle_pixels(world, view, width, height);
      ASSERT_GT(cv::countNonZero(car), 20) << view;
      const cv::Rect box = cv::boundingRect(car);
      Renderer renderer(world.model(), width, height);
      const cv::Mat picture = renderer.frame(world.data(), width, height, view);
      for (const std::string outcome : {"rollover", "out_of_bounds", "controller_timeout", "success"}) {
        HudInfo hud;
        hud.controller = "pid";
        hud.route = "east";
        hud.completion = 0.4;
        hud.outcome = outcome;
        cv::Mat frame = picture.clone();
        draw_hud(frame, hud);
        cv::Mat changed;
        cv::absdiff(frame(box), picture(box), changed);
        cv::cvtColor(changed, changed, cv::COLOR_BGR2GRAY);
        EXPECT_EQ(cv::countNonZero(changed), 0)
            << "the HUD with \"" << outcome << "\" covers the car's box " << box << " in the " << view << " view at "
            << width << "x" << height;
      }
    }
  }
}

// The mean brightness of each image column in `band`.
std::vector<double> column_brightness(const cv::Mat& bgr, cv::Rect band) {
  cv::Mat grey;
  cv::cvtColor(bgr(band), grey, cv::COLOR_BGR2GRAY);
  cv::Mat columns;
  cv::reduce(grey, columns, 0, cv::REDUCE_AVG, CV_64F);
  return std::vector<double>(columns.begin<double>(), columns.end<double>());
}

double spread(const std::vector<double>& v) {
  double mean = 0, square = 0;
  for (double x : v) mean += x / v.size();
  for (double x : v) square += (x - mean) * (x - mean) / v.size();
  return std::sqrt(square);
}

TEST(VideoFrames, TopViewShadesTheReliefOfADitch) {
  // a ditch 1.5 m deep and 4 m wide, 15 m east of the car; the top view shows 3 px per metre here
  World world(route_east(60), ground(1.5, 15, 4));
  world.reset(0);
  Renderer renderer(world.model(), 320, 180);
  const cv::Mat top = renderer.frame(world.data(), 320, 180, "top");
  constexpr double kPixelsPerMetre = 180 / 60.0;
  const int ditch_col = 160 + static_cast<int>(std::lround(15 * kPixelsPerMetre));
  const int flat_col = 160 - static_cast<int>(std::lround(25 * kPixelsPerMetre));
  const int half = static_cast<int>(std::lround(4 * kPixelsPerMetre));
  // rows north of the car, so only the ground is in the bands
  const cv::Rect across_ditch(ditch_col - half, 10, 2 * half, 60), flat(flat_col - half, 10, 2 * half, 60);
  const double ditch = spread(column_brightness(top, across_ditch));
  const double ground = spread(column_brightness(top, flat));
  EXPECT_GT(ditch, 5.0) << "brightness across the ditch varies by " << ditch << " (flat ground: " << ground << ")";
  EXPECT_GT(ditch, 4 * ground);
}

// How many pixels the radius of a sphere of `radius` metres at `centre` spans in a frame `rows` high
// from the model camera `camera`; negative when it is behind the camera.
double apparent_radius(const World& world, const std::string& camera, const SceneMarkers::Point& centre,
                       double radius, int rows) {
  const mjModel* m = world.model();
  const int id = mj_name2id(m, mjOBJ_CAMERA, camera.c_str());
  const mjtNum* eye = world.data()->cam_xpos + 3 * id;
  const mjtNum* axes = world.data()->cam_xmat + 9 * id;  // columns: right, up, backwards
  const double d[3] = {centre.x - eye[0], centre.y - eye[1], centre.z - eye[2]};
  const double depth = -(d[0] * axes[2] + d[1] * axes[5] + d[2] * axes[8]);
  const double focal = 0.5 * rows / std::tan(0.5 * m->cam_fovy[id] * M_PI / 180.0);
  return focal * radius / depth;
}

TEST(VideoFrames, ChaseViewDrawsOnlyWaypointsAheadAtAReadableSize) {
  // pid's waypoints are the route's start, its goal 80 m east and a point beyond
  const Route route = route_east(80, 6.0);
  std::shared_ptr<Controller> controller = default_registry().create("pid");
  int steps_with_start_behind = 0;
  auto observer = [&](const World& world, const Observation&, const Action&, const Controller& c) {
    const PlanView plan = c.plan_view();
    const Vec2 here = world.state().pose.position();
    if (!plan.waypoints.empty() && here.x - plan.waypoints.front().x > 3.0) ++steps_with_start_behind;
    const SceneMarkers markers = plan_markers(world, plan, "chase");
    for (const auto& w : markers.waypoints) {
      EXPECT_GT(w.centre.x, here.x) << "a waypoint behind the car at t " << world.time();
      const double pixels = apparent_radius(world, "chase", w.centre, w.radius, 360);
      EXPECT_GT(pixels, 3.0) << "a waypoint " << w.centre.x - here.x << " m ahead is a dot at t " << world.time();
      EXPECT_LT(pixels, 16.0) << "a waypoint " << w.centre.x - here.x << " m ahead looms at t " << world.time();
    }
  };
  const EpisodeRecord record = run_episode(route, ground(), controller, 0, {}, observer);
  EXPECT_EQ(record.outcome, Outcome::timeout);
  EXPECT_GT(steps_with_start_behind, 10) << "the car never left its start waypoint behind";
}

TEST(VideoFrames, HudShowsTheRecordedCompletion) {
  std::shared_ptr<Controller> controller = default_registry().create("pid");
  HudInfo last;
  auto observer = [&](const World& world, const Observation&, const Action& action, const Controller& c) {
    last = hud_info(world, action, c);
  };
  const EpisodeRecord record = run_episode(route_east(40), ground(), controller, 0, {}, observer);
  ASSERT_EQ(record.outcome, Outcome::success);
  char recorded[32];
  std::snprintf(recorded, sizeof recorded, "completion %.2f", record.completion);
  EXPECT_EQ(completion_text(last.completion), recorded);
  EXPECT_EQ(last.outcome, "success");
}

}  // namespace
}  // namespace offroad
