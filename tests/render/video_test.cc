#include "render/video.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "offroad/error.h"
#include "../command.h"
#include "mjcf_fixture.h"
#include "render/renderer.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) { return test::temp_dir("render/" + name); }

cv::Mat synthetic_frame(int i, int width, int height) {
  cv::Mat frame(height, width, CV_8UC3, cv::Scalar(90, 120, 60));
  cv::rectangle(frame, cv::Rect(10 + 6 * i, height / 3, 30, 30), cv::Scalar(255, 255, 255), cv::FILLED);
  return frame;
}

TEST(VideoWriter, WritesBrowserPlayableH264) {
  const fs::path dir = temp_dir("h264");
  const fs::path file = dir / "clip.mp4";
  constexpr int kFrames = 24, kWidth = 160, kHeight = 96;
  {
    VideoWriter writer(file, kWidth, kHeight, 12.0);
    for (int i = 0; i < kFrames; ++i) writer.write(synthetic_frame(i, kWidth, kHeight));
    EXPECT_EQ(writer.frames_written(), kFrames);
    // nothing appears under the final name until the file is complete
    EXPECT_FALSE(fs::exists(file));
    writer.close();
  }
  ASSERT_TRUE(fs::exists(file));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1)
      << "temporary files left behind";

  cv::VideoCapture capture(file.string());
  ASSERT_TRUE(capture.isOpened());
  std::vector<cv::Mat> frames;
  for (cv::Mat f; capture.read(f);) frames.push_back(f.clone());
  ASSERT_EQ(static_cast<int>(frames.size()), kFrames);
  EXPECT_EQ(frames.front().cols, kWidth);
  EXPECT_EQ(frames.front().rows, kHeight);
  // the moving square: first and last frames differ, and each decodes close to what was written
  EXPECT_GT(cv::norm(frames.front(), frames.back(), cv::NORM_L1) / frames.front().total(), 5.0);
  // each decoded frame is closest to the frame written at its index (none dropped or repeated)
  auto distance = [&](int decoded, int written) {
    return cv::norm(frames[decoded], synthetic_frame(written, kWidth, kHeight), cv::NORM_L1);
  };
  for (int i : {1, 5, 12, kFrames - 2}) {
    EXPECT_LT(distance(i, i), distance(i, i - 1)) << "frame " << i;
    EXPECT_LT(distance(i, i), distance(i, i + 1)) << "frame " << i;
  }

  const std::string probe = test::shell("ffprobe -v error -select_streams v:0 -show_entries "
                                        "stream=codec_name,pix_fmt -of default=noprint_wrappers=1 " +
                                        test::shell_quoted(file))
                                .output;
  EXPECT_NE(probe.find("codec_name=h264"), std::string::npos) << probe;
  EXPECT_NE(probe.find("pix_fmt=yuv420p"), std::string::npos) << probe;

  // faststart: the index (moov) precedes the media data (mdat), so a browser can start playing
  std::ifstream in(file, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t moov = bytes.find("moov"), mdat = bytes.find("mdat");
  ASSERT_NE(moov, std::string::npos);
  ASSERT_NE(mdat, std::string::npos);
  EXPECT_LT(moov, mdat);
}

TEST(VideoWriter, RejectsBadSizesAndFrames) {
  const fs::path dir = temp_dir("bad");
  EXPECT_THROW(VideoWriter(dir / "odd.mp4", 161, 96, 10), InputError);
  EXPECT_THROW(VideoWriter(dir / "fps.mp4", 160, 96, 0), InputError);
  VideoWriter writer(dir / "clip.mp4", 160, 96, 10);
  try {
    writer.write(cv::Mat(90, 160, CV_8UC3));
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("clip.mp4"), std::string::npos) << e.what();
  }
  writer.close();
  // no frame was accepted, so there is no file
  EXPECT_FALSE(fs::exists(dir / "clip.mp4"));
}

TEST(VideoWriter, RenderedChaseVideoWithHudAndInset) {
  auto model = test::load_model(test::vehicle_scene());
  auto data = test::make_data(model.get());
  Renderer renderer(model.get(), 320, 180);
  const fs::path file = temp_dir("chase") / "chase.mp4";
  constexpr int kFrames = 15;
  {
    VideoWriter writer(file, 320, 180, 10);
    for (int i = 0; i < kFrames; ++i) {
      data->time = 0.1 * i;
      data->mocap_pos[0] = 0.8 * i;  // drive east
      mj_forward(model.get(), data.get());
      cv::Mat frame = renderer.frame(data.get(), 320, 180, "chase");
      draw_inset(frame, renderer.frame(data.get(), 96, 64, "onboard"));
      HudInfo hud;
      hud.time = data->time;
      hud.speed = 8.0;
      hud.completion = i / double(kFrames - 1);
      hud.controller = "pid";
      hud.route = "test-route";
      draw_hud(frame, hud);
      writer.write(frame);
    }
  }
  cv::VideoCapture capture(file.string());
  ASSERT_TRUE(capture.isOpened());
  std::vector<cv::Mat> frames;
  for (cv::Mat f; capture.read(f);) frames.push_back(f.clone());
  ASSERT_EQ(static_cast<int>(frames.size()), kFrames);
  // the ground texture scrolls under the following camera
  EXPECT_GT(cv::norm(frames.front(), frames.back(), cv::NORM_L1) / frames.front().total(), 2.0);
}

TEST(Hud, DrawsPanelBarsAndBannerInPlace) {
  cv::Mat plain(360, 640, CV_8UC3, cv::Scalar(200, 200, 200));
  HudInfo info;
  info.time = 12.3;
  info.speed = 4.2;
  info.steer = 0.5;
  info.throttle = -0.6;
  info.completion = 0.5;
  info.controller = "tadpo-student";
  info.route = "hybrid-07";
  cv::Mat running = plain.clone();
  draw_hud(running, info);
  // the status panel darkens the top-left corner, the picture's middle stays untouched
  EXPECT_LT(cv::mean(running(cv::Rect(20, 20, 40, 40)))[0], 150);
  EXPECT_EQ(cv::norm(running(cv::Rect(260, 120, 120, 60)), plain(cv::Rect(260, 120, 120, 60)), cv::NORM_L1), 0);
  // the completion bar is filled on the left half and not on the right
  const cv::Vec3b filled = running.at<cv::Vec3b>(360 - 14, 200);
  const cv::Vec3b empty = running.at<cv::Vec3b>(360 - 14, 500);
  EXPECT_NE(filled, empty);
  // an outcome adds a banner just above the bar, where it hides no car: the middle stays untouched
  info.outcome = "success";
  cv::Mat finished = plain.clone();
  draw_hud(finished, info);
  EXPECT_GT(cv::norm(finished(cv::Rect(260, 290, 120, 25)), plain(cv::Rect(260, 290, 120, 25)), cv::NORM_L1), 0);
  EXPECT_EQ(cv::norm(finished(cv::Rect(260, 120, 120, 60)), plain(cv::Rect(260, 120, 120, 60)), cv::NORM_L1), 0);
  cv::Mat grey(10, 10, CV_8UC1);
  EXPECT_THROW(draw_hud(grey, info), InputError);
}

TEST(Hud, InsetGoesTopRightAtTheRequestedWidth) {
  cv::Mat frame(360, 640, CV_8UC3, cv::Scalar(0, 0, 0));
  const cv::Mat inset(64, 64, CV_8UC3, cv::Scalar(0, 0, 255));
  draw_inset(frame, inset, 0.25);
  cv::Mat red;
  cv::inRange(frame, cv::Scalar(0, 0, 250), cv::Scalar(5, 5, 255), red);
  const cv::Rect box = cv::boundingRect(red);
  EXPECT_EQ(box.width, 160);
  EXPECT_EQ(box.height, 160);
  EXPECT_GT(box.x, 640 - 160 - 20);
  EXPECT_LT(box.y, 20);
}

TEST(Hud, DepthImagesBecomeColourPictures) {
  Image depth;
  depth.width = 2;
  depth.height = 1;
  depth.channels = 1;
  depth.data = {1.0f, 100.0f};
  const cv::Mat bgr = image_to_bgr(depth, 30.0);
  ASSERT_EQ(bgr.type(), CV_8UC3);
  const cv::Vec3b near = bgr.at<cv::Vec3b>(0, 0), far = bgr.at<cv::Vec3b>(0, 1);
  EXPECT_GT(near[0] + near[1] + near[2], far[0] + far[1] + far[2]);
  depth.data.pop_back();
  EXPECT_THROW(image_to_bgr(depth), InputError);
}

}  // namespace
}  // namespace offroad
