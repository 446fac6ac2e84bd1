// Episode videos end to end: views, the planner's markers drawn into the scene, side-by-side
// comparisons and videos of evaluated episodes, checked by decoding the MP4s.
#include "harness/video_episode.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "../temp_dir.h"
#include "harness/evaluation.h"
#include "offroad/error.h"
#include "offroad/registry.h"
#include "scenario/suite.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) { return test::temp_dir("video_episode/" + name); }

std::vector<cv::Mat> decode(const fs::path& file) {
  cv::VideoCapture capture(file.string());
  std::vector<cv::Mat> frames;
  if (!capture.isOpened()) return frames;
  for (cv::Mat f; capture.read(f);) frames.push_back(f.clone());
  return frames;
}

double mean_difference(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_L1) / a.total(); }

// Pixels of the waypoint markers' colour: amber lit with emission reads as saturated yellow (BGR about
// 45, 250, 250); the HUD's amber accents (60, 200, 255) stay outside the range.
int marker_pixels(const cv::Mat& bgr) {
  cv::Mat mask;
  cv::inRange(bgr, cv::Scalar(0, 225, 225), cv::Scalar(110, 255, 255), mask);
  return cv::countNonZero(mask);
}

VideoConfig short_clip(const std::string& controller, const fs::path& out, double seconds = 3.0) {
  const Suite suite = load_suite("hybrid");
  VideoConfig config;
  config.controller = controller;
  config.suite = suite.name;
  config.route = suite.routes.at(0);
  config.route.time_limit_s = seconds;
  config.out = out;
  config.style.width = 192;
  config.style.height = 108;
  return config;
}

TEST(EpisodeVideo, DecodesToOneFramePerStepPlusTheHeldEnding) {
  const fs::path out = temp_dir("chase") / "pid.mp4";
  const EpisodeRecord record = render_episode_video(short_clip("pid", out), default_registry());
  EXPECT_EQ(record.outcome, Outcome::timeout);
  EXPECT_EQ(record.decisions, 30);
  const auto frames = decode(out);
  // 30 steps, then the outcome frame held for one second at 10 frames/s
  ASSERT_EQ(frames.size(), 40u);
  EXPECT_EQ(frames[0].cols, 192);
  EXPECT_EQ(frames[0].rows, 108);
  const double motion = mean_difference(frames[0], frames[29]);
  EXPECT_GT(motion, 2.0) << "the picture does not change over time";
  // held frames differ only by the encoder refining a still picture
  EXPECT_LT(mean_difference(frames[38], frames[39]), motion / 4) << "the ending is not held";
}

TEST(EpisodeVideo, ViewsShowDifferentPictures) {
  const fs::path dir = temp_dir("views");
  std::vector<cv::Mat> first;
  for (const std::string view : {"chase", "onboard", "top"}) {
    VideoConfig config = short_clip("pid", dir / (view + ".mp4"), 1.0);
    config.style.view = view;
    render_episode_video(config, default_registry());
    const auto frames = decode(config.out);
    ASSERT_FALSE(frames.empty()) << view;
    first.push_back(frames[5]);
  }
  EXPECT_GT(mean_difference(first[0], first[1]), 10.0);
  EXPECT_GT(mean_difference(first[0], first[2]), 10.0);
  EXPECT_GT(mean_difference(first[1], first[2]), 10.0);

  VideoConfig bad = short_clip("pid", dir / "bad.mp4", 1.0);
  bad.style.view = "sideways";
  EXPECT_THROW(render_episode_video(bad, default_registry()), InputError);
  EXPECT_FALSE(fs::exists(bad.out));
}

// Drives slowly ahead looking through the onboard depth camera.
class DepthCameraController : public Controller {
 public:
  std::string name() const override { return "depth-camera"; }
  ObservationSpec observation_spec() const override {
    ObservationSpec spec;
    spec.depth = true;
    return spec;
  }
  void reset(const EpisodeContext&) override {}
  Action decide(const Observation& observation) override {
    EXPECT_EQ(observation.depth.width, 64);
    return {0.0, 0.3};
  }
};

TEST(EpisodeVideo, InsetShowsTheCameraObservationOrAForcedDepthImage) {
  ControllerRegistry registry;
  registry.add({"pid", "", [] { return default_registry().create("pid"); }});
  registry.add({"depth-camera", "", [] { return std::make_unique<DepthCameraController>(); }});
  const fs::path dir = temp_dir("inset");
  auto corner = [&](const std::string& controller, const std::string& inset) {
    VideoConfig config = short_clip(controller, dir / (controller + "-" + inset + ".mp4"), 1.0);
    config.style.inset = inset;
    render_episode_video(config, registry);
    const auto frames = decode(config.out);
    EXPECT_GT(frames.size(), 5u);
    return frames.size() > 5 ? frames[5](cv::Rect(192 - 60, 4, 56, 40)).clone() : cv::Mat(40, 56, CV_8UC3);
  };
  // pid has no camera: "auto" shows nothing, "depth" renders one
  EXPECT_LT(mean_difference(corner("pid", "auto"), corner("pid", "none")), 1.0);
  EXPECT_GT(mean_difference(corner("pid", "depth"), corner("pid", "none")), 20.0);
  // a camera controller's own observation is shown
  EXPECT_GT(mean_difference(corner("depth-camera", "auto"), corner("depth-camera", "none")), 20.0);

  VideoConfig bad = short_clip("pid", dir / "bad.mp4", 1.0);
  bad.style.inset = "sometimes";
  EXPECT_THROW(render_episode_video(bad, registry), InputError);
}

TEST(EpisodeVideo, WaypointsAreDrawnIntoTheScene) {
  const fs::path dir = temp_dir("markers");
  VideoConfig with = short_clip("pid", dir / "with.mp4", 1.0);
  with.style.view = "top";
  with.style.width = 320;
  with.style.height = 180;
  with.style.inset = "none";
  VideoConfig without = with;
  without.out = dir / "without.mp4";
  without.style.draw_plan = false;
  render_episode_video(with, default_registry());
  render_episode_video(without, default_registry());
  const auto a = decode(with.out), b = decode(without.out);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GT(a.size(), 5u);
  // the same episode from the same camera: only the markers differ, and they are yellow spheres
  EXPECT_GT(mean_difference(a[5], b[5]), 0.5);
  EXPECT_GT(marker_pixels(a[5]), 100);
  EXPECT_LT(marker_pixels(b[5]), marker_pixels(a[5]) / 5);
}

TEST(EpisodeVideo, CompareRendersTwoControllersSideBySide) {
  const fs::path out = temp_dir("compare") / "pid_vs_straight.mp4";
  VideoConfig config = short_clip("", out, 2.0);
  const auto records = render_comparison_video(config, {"pid"}, {"straight"}, default_registry());
  ASSERT_EQ(records.size(), 2u);
  EXPECT_EQ(records[0].controller, "pid");
  EXPECT_EQ(records[1].controller, "straight");
  const auto frames = decode(out);
  ASSERT_EQ(frames.size(), 30u);  // 20 steps each, then the ending held for 1 s
  EXPECT_EQ(frames[0].cols, 2 * 192);
  EXPECT_EQ(frames[0].rows, 108);
  const cv::Mat& last = frames[19];
  EXPECT_GT(mean_difference(last(cv::Rect(0, 0, 192, 108)), last(cv::Rect(192, 0, 192, 108))), 2.0);

  EXPECT_THROW(render_comparison_video(config, {"pid"}, {"nosuch"}, default_registry()), InputError);
}

TEST(EpisodeVideo, EvaluationVideosOfAllOrOnlyTheFailures) {
  EvalConfig eval;
  eval.controller = "straight";
  eval.suite = "hybrid";
  eval.routes = 1;
  eval.progress = false;
  eval.episode.world.stuck_time_s = 4.0;  // end the naive controller's episode early
  const EvalResult result = run_evaluation(eval, default_registry());
  ASSERT_EQ(result.records.size(), 1u);
  const bool failed = result.records[0].outcome != Outcome::success;
  VideoStyle style;
  style.width = 128;
  style.height = 72;
  const fs::path dir = temp_dir("eval");
  const auto all = render_evaluation_videos(eval, result, dir / "all", VideoSelection::all, style, default_registry());
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].filename(), result.records[0].route + "-seed0.mp4");
  EXPECT_FALSE(decode(all[0]).empty());
  std::ifstream index(dir / "all" / "videos.json");
  const nlohmann::json j = nlohmann::json::parse(index);
  EXPECT_EQ(j["videos"][0]["outcome"], j["videos"][0]["video_outcome"]) << "the re-run is not the same episode";

  const auto failures =
      render_evaluation_videos(eval, result, dir / "failures", VideoSelection::failures, style, default_registry());
  EXPECT_EQ(failures.size(), failed ? 1u : 0u);
  EXPECT_THROW(video_selection_from_name("some"), InputError);
}

}  // namespace
}  // namespace offroad
