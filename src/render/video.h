// H.264 MP4 writing and the heads-up display drawn onto video frames.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "offroad/geometry.h"
#include "offroad/observation.h"

namespace offroad {

/// Writes BGR frames of a fixed size to an H.264 MP4 (yuv420p, faststart) that plays in a browser.
class VideoWriter {
 public:
  /// Throws InputError naming the file if it cannot be opened or H.264 is unavailable.
  VideoWriter(const std::filesystem::path& file, int width, int height, double fps);
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;
  void write(const cv::Mat& bgr_frame);
  /// Finishes the file (also done by the destructor). The file appears complete or not at all.
  void close();
  int frames_written() const { return frames_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int frames_ = 0;
};

/// What the HUD shows.
struct HudInfo {
  double time = 0, speed = 0, steer = 0, throttle = 0;
  double completion = 0;         ///< the episode's completion metric so far (EpisodeRecord::completion)
  std::string controller;
  std::string route;
  std::string outcome;           ///< empty while running
};

/// Draws the HUD onto a frame in place.
void draw_hud(cv::Mat& frame, const HudInfo& info);
/// The HUD's label of the completion bar, formatted as `offroad eval` and `render` print the
/// record's completion: "completion 0.98".
std::string completion_text(double completion);
/// Pastes `inset` (any size, resized to `fraction` of the frame width) into the frame's top-right corner.
/// Grey insets are converted to BGR; small insets are enlarged with nearest-neighbour sampling.
void draw_inset(cv::Mat& frame, const cv::Mat& inset, double fraction = 0.3);
/// A BGR 8-bit picture of an observation image, e.g. for draw_inset: 3-channel colour as is,
/// 1-channel depth colour-mapped with near bright and `max_depth` metres or farther dark.
cv::Mat image_to_bgr(const Image& image, double max_depth = 30.0);

}  // namespace offroad
