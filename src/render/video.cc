#include "render/video.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "core/paths.h"
#include "offroad/error.h"

extern char** environ;

namespace offroad {
namespace {

std::string slurp(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::stringstream text;
  text << in.rdbuf();
  std::string s = text.str();
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
  return s;
}

// Writes all of `size` bytes to a pipe. SIGPIPE is blocked on this thread for the duration, so an
// encoder that died turns into an error return (EPIPE) instead of killing the whole process.
bool write_all(int fd, const unsigned char* bytes, size_t size) {
  sigset_t pipe_signal, previous;
  sigemptyset(&pipe_signal);
  sigaddset(&pipe_signal, SIGPIPE);
  pthread_sigmask(SIG_BLOCK, &pipe_signal, &previous);
  bool ok = true;
  while (size > 0) {
    const ssize_t n = ::write(fd, bytes, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      ok = false;
      break;
    }
    bytes += n;
    size -= static_cast<size_t>(n);
  }
  if (!ok && errno == EPIPE && !sigismember(&previous, SIGPIPE)) {
    // consume the pending SIGPIPE this thread raised before unblocking it
    const timespec zero{0, 0};
    sigtimedwait(&pipe_signal, nullptr, &zero);
  }
  pthread_sigmask(SIG_SETMASK, &previous, nullptr);
  return ok;
}

}  // namespace

struct VideoWriter::Impl {
  std::filesystem::path file, target, partial, log;
  int width = 0, height = 0;
  int pipe_fd = -1;
  pid_t encoder = -1;
  bool failed = false;

  // Ends the encoder and returns its exit status (-1 if it did not exit normally).
  int finish_encoder() {
    if (pipe_fd >= 0) ::close(pipe_fd);
    pipe_fd = -1;
    int status = 0;
    if (encoder > 0) {
      while (waitpid(encoder, &status, 0) < 0 && errno == EINTR) {
      }
    }
    encoder = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

  std::string encoder_log() const {
    const std::string text = slurp(log);
    return text.empty() ? "no message" : text;
  }

  void remove_temporaries() {
    std::error_code ignored;
    std::filesystem::remove(partial, ignored);
    std::filesystem::remove(log, ignored);
  }
};

VideoWriter::VideoWriter(const std::filesystem::path& file, int width, int height, double fps)
    : impl_(new Impl) {
  Impl& v = *impl_;
  if (width <= 0 || height <= 0 || width % 2 || height % 2)
    throw InputError("video '" + file.string() + "': frame size " + std::to_string(width) + "x" +
                     std::to_string(height) + " must be positive and even (H.264 yuv420p)");
  if (!(fps > 0 && fps <= 1000))
    throw InputError("video '" + file.string() + "': fps " + std::to_string(fps) +
                     " must be in (0, 1000]");
  v.file = file;
  v.width = width;
  v.height = height;
  // only ever a regular file is replaced (a link is written through to its target)
  v.target = output_target(file);
  const std::filesystem::path folder = v.target.has_parent_path() ? v.target.parent_path() : ".";
  // The encoder writes beside the target and the file is renamed into place when complete.
  const std::string hidden = std::string(".").append(v.target.filename().string());
  v.partial = folder / std::string(hidden).append(".part");
  v.log = folder / std::string(hidden).append(".log");

  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0)
    throw std::runtime_error("video '" + file.string() + "': pipe: " + std::strerror(errno));

  char rate[32];
  std::snprintf(rate, sizeof rate, "%.6g", fps);
  const std::string size = std::to_string(width) + "x" + std::to_string(height);
  const std::string partial_name = v.partial.string();
  std::vector<std::string> args = {"ffmpeg",   "-nostdin", "-hide_banner", "-loglevel",  "error",
                                   "-y",       "-f",       "rawvideo",     "-pix_fmt",   "bgr24",
                                   "-s",       size,       "-r",           rate,         "-i",
                                   "-",        "-an",      "-c:v",         "libx264",    "-preset",
                                   "superfast", "-crf",     "23",           "-pix_fmt",   "yuv420p",
                                   "-movflags", "+faststart", "-f",        "mp4",        partial_name};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[0], 0);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, v.log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  const int spawned = posix_spawnp(&v.encoder, "ffmpeg", &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(fds[0]);
  if (spawned != 0) {
    ::close(fds[1]);
    v.encoder = -1;
    throw InputError("video '" + file.string() + "': cannot start the ffmpeg program (" +
                     std::strerror(spawned) + "); install the Debian package 'ffmpeg'");
  }
  v.pipe_fd = fds[1];
}

VideoWriter::~VideoWriter() {
  try {
    close();
  } catch (const std::exception&) {
    // a destructor cannot report; close() already removed the incomplete file
  }
}

void VideoWriter::write(const cv::Mat& bgr_frame) {
  Impl& v = *impl_;
  if (v.pipe_fd < 0)
    throw std::logic_error("internal error: VideoWriter::write after close for '" + v.file.string() + "'");
  if (bgr_frame.type() != CV_8UC3 || bgr_frame.cols != v.width || bgr_frame.rows != v.height)
    throw InputError("video '" + v.file.string() + "': frame is " + std::to_string(bgr_frame.cols) +
                     "x" + std::to_string(bgr_frame.rows) + " with " +
                     std::to_string(bgr_frame.channels()) + " channels, expected " +
                     std::to_string(v.width) + "x" + std::to_string(v.height) + " BGR 8-bit");
  const cv::Mat packed = bgr_frame.isContinuous() ? bgr_frame : bgr_frame.clone();
  if (!write_all(v.pipe_fd, packed.data, packed.total() * packed.elemSize())) {
    v.failed = true;
    v.finish_encoder();
    const std::string message = v.encoder_log();
    v.remove_temporaries();
    throw InputError("video '" + v.file.string() + "': the ffmpeg encoder stopped: " + message);
  }
  ++frames_;
}

void VideoWriter::close() {
  Impl& v = *impl_;
  if (v.encoder < 0 && v.pipe_fd < 0) return;
  const int status = v.finish_encoder();
  if (frames_ == 0) {
    v.remove_temporaries();
    return;
  }
  if (status != 0) {
    const std::string message = v.encoder_log();
    v.remove_temporaries();
    throw InputError("video '" + v.file.string() + "': ffmpeg exited with status " +
                             std::to_string(status) + ": " + message);
  }
  std::error_code error;
  std::filesystem::rename(v.partial, v.target, error);
  v.remove_temporaries();
  if (error)
    throw InputError("video '" + v.file.string() + "': cannot move the finished file into place: " +
                             error.message());
}

// ---------------------------------------------------------------------------------------------
// Heads-up display

namespace {

const cv::Scalar kWhite(245, 245, 245);
const cv::Scalar kGrey(190, 190, 190);
const cv::Scalar kPanel(28, 24, 20);
const cv::Scalar kAccent(60, 200, 255);    // amber (BGR)
const cv::Scalar kGreen(90, 210, 90);
const cv::Scalar kRed(70, 70, 235);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

// Blends a solid colour over `rect` (clipped to the frame) with opacity `alpha`.
void shade(cv::Mat& frame, cv::Rect rect, const cv::Scalar& colour, double alpha) {
  rect &= cv::Rect(0, 0, frame.cols, frame.rows);
  if (rect.empty()) return;
  cv::Mat roi = frame(rect);
  const cv::Mat solid(roi.size(), roi.type(), colour);
  cv::addWeighted(solid, alpha, roi, 1.0 - alpha, 0.0, roi);
}

// Text with a dark halo so it reads on any background.
void text(cv::Mat& frame, const std::string& s, cv::Point origin, double scale, const cv::Scalar& colour,
          int thickness) {
  cv::putText(frame, s, origin, kFont, scale, cv::Scalar(0, 0, 0), thickness + 2, cv::LINE_AA);
  cv::putText(frame, s, origin, kFont, scale, colour, thickness, cv::LINE_AA);
}

// Shortens `s` with ".." until it fits in `max_width` pixels.
std::string fit(const std::string& s, double scale, int thickness, int max_width) {
  int baseline = 0;
  if (cv::getTextSize(s, kFont, scale, thickness, &baseline).width <= max_width) return s;
  std::string cut = s;
  while (!cut.empty() && cv::getTextSize(cut + "..", kFont, scale, thickness, &baseline).width > max_width)
    cut.pop_back();
  return cut + "..";
}

std::string fixed(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value);
  return buffer;
}

// A horizontal bar centred on zero: value in [-1, 1] fills from the middle towards its sign's side.
void centred_bar(cv::Mat& frame, cv::Rect rect, double value, bool positive_left,
                 const cv::Scalar& positive, const cv::Scalar& negative) {
  value = std::clamp(value, -1.0, 1.0);
  shade(frame, rect, cv::Scalar(70, 70, 70), 0.8);
  const int mid = rect.x + rect.width / 2;
  const int extent = static_cast<int>(std::lround(std::abs(value) * rect.width / 2.0));
  const bool leftwards = (value > 0) == positive_left;
  const cv::Rect fill = leftwards ? cv::Rect(mid - extent, rect.y, extent, rect.height)
                                  : cv::Rect(mid, rect.y, extent, rect.height);
  if (extent > 0) cv::rectangle(frame, fill, value > 0 ? positive : negative, cv::FILLED);
  cv::line(frame, {mid, rect.y - 2}, {mid, rect.y + rect.height + 1}, kWhite, 1, cv::LINE_AA);
}

bool is_good_outcome(const std::string& outcome) {
  std::string lower = outcome;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  return lower.find("success") != std::string::npos || lower.find("goal") != std::string::npos;
}

}  // namespace

void draw_hud(cv::Mat& frame, const HudInfo& info) {
  if (frame.empty() || frame.type() != CV_8UC3)
    throw InputError("draw_hud: the frame must be a non-empty BGR 8-bit image");
  // lay out for 640 x 360 and scale with the frame height
  const double s = frame.rows / 360.0;
  auto px = [s](double v) { return static_cast<int>(std::lround(v * s)); };
  const int thin = std::max(1, px(1.0));
  const int bold = std::max(1, px(1.6));

  // status panel, top-left
  const cv::Rect panel(px(10), px(10), px(216), px(116));
  shade(frame, panel, kPanel, 0.62);
  cv::rectangle(frame, cv::Rect(panel.x, panel.y, px(3), panel.height), kAccent, cv::FILLED);
  const int left = panel.x + px(12);
  const int inner = panel.width - px(20);
  text(frame, fit(info.controller.empty() ? "controller" : info.controller, 0.56 * s, bold, inner),
       {left, panel.y + px(22)}, 0.56 * s, kWhite, bold);
  text(frame, fit(info.route.empty() ? "route" : info.route, 0.42 * s, thin, inner),
       {left, panel.y + px(40)}, 0.42 * s, kGrey, thin);
  text(frame, "t " + fixed(info.time, 1) + " s", {left, panel.y + px(62)}, 0.48 * s, kWhite, thin);
  text(frame, fixed(info.speed, 1) + " m/s", {left + px(92), panel.y + px(62)}, 0.48 * s, kWhite, thin);

  const int bar_x = left + px(62);
  const int bar_w = panel.x + panel.width - px(12) - bar_x;
  text(frame, "steer", {left, panel.y + px(84)}, 0.40 * s, kGrey, thin);
  centred_bar(frame, cv::Rect(bar_x, panel.y + px(75), bar_w, px(9)), info.steer,
              /*positive_left=*/true, kAccent, kAccent);
  text(frame, "throttle", {left, panel.y + px(104)}, 0.40 * s, kGrey, thin);
  centred_bar(frame, cv::Rect(bar_x, panel.y + px(95), bar_w, px(9)), info.throttle,
              /*positive_left=*/false, kGreen, kRed);

  // completion, along the bottom
  const double completion = std::clamp(info.completion, 0.0, 1.0);
  const cv::Rect track(px(14), frame.rows - px(26), frame.cols - px(28), px(14));
  shade(frame, cv::Rect(track.x - px(4), track.y - px(4), track.width + px(8), track.height + px(8)),
        kPanel, 0.55);
  shade(frame, track, cv::Scalar(80, 80, 80), 0.7);
  const int filled = static_cast<int>(std::lround(completion * track.width));
  if (filled > 0) cv::rectangle(frame, cv::Rect(track.x, track.y, filled, track.height), kAccent, cv::FILLED);
  text(frame, completion_text(info.completion), {track.x + px(6), track.y + track.height - px(3)}, 0.40 * s,
       kWhite, thin);

  // Outcome banner, centred just above the completion bar. Every view keeps the car in the middle
  // band of the picture (the chase camera rides 9 m behind and above it, the top view is centred on
  // it), where a centred banner hid the car at the moment it failed; the bottom band shows only the
  // ground the car has left behind.
  if (!info.outcome.empty()) {
    const double scale = 0.9 * s;
    const int thick = std::max(2, px(2.0));
    const int pad = px(9);
    int baseline = 0;
    const std::string banner = fit(info.outcome, scale, thick, frame.cols - px(60));
    const cv::Size size = cv::getTextSize(banner, kFont, scale, thick, &baseline);
    const int bottom = track.y - px(12);
    const cv::Rect box((frame.cols - size.width) / 2 - 2 * pad, bottom - size.height - 2 * pad,
                       size.width + 4 * pad, size.height + 2 * pad);
    const cv::Scalar colour = is_good_outcome(info.outcome) ? kGreen : kRed;
    shade(frame, box, kPanel, 0.7);
    cv::rectangle(frame, box, colour, std::max(1, px(2)), cv::LINE_AA);
    text(frame, banner, {(frame.cols - size.width) / 2, bottom - pad}, scale, colour, thick);
  }
}

std::string completion_text(double completion) { return "completion " + fixed(completion, 2); }

void draw_inset(cv::Mat& frame, const cv::Mat& inset, double fraction) {
  if (frame.empty() || frame.type() != CV_8UC3)
    throw InputError("draw_inset: the frame must be a non-empty BGR 8-bit image");
  if (inset.empty() || inset.depth() != CV_8U || (inset.channels() != 1 && inset.channels() != 3))
    throw InputError("draw_inset: the inset must be a non-empty 8-bit grey or BGR image");
  if (!(fraction > 0 && fraction <= 1))
    throw InputError("draw_inset: fraction " + std::to_string(fraction) + " must be in (0, 1]");
  const int margin = std::max(2, static_cast<int>(std::lround(frame.rows / 36.0)));
  const int border = std::max(1, frame.rows / 240);
  int width = static_cast<int>(std::lround(fraction * frame.cols));
  int height = static_cast<int>(std::lround(static_cast<double>(width) * inset.rows / inset.cols));
  const int max_height = frame.rows - 2 * margin - 2 * border;
  if (height > max_height) {
    height = max_height;
    width = static_cast<int>(std::lround(static_cast<double>(height) * inset.cols / inset.rows));
  }
  width = std::min(width, frame.cols - 2 * margin - 2 * border);
  if (width <= 0 || height <= 0) return;
  cv::Mat colour;
  if (inset.channels() == 1)
    cv::cvtColor(inset, colour, cv::COLOR_GRAY2BGR);
  else
    colour = inset;
  cv::Mat resized;
  // nearest-neighbour keeps a 64 x 64 observation's pixels visible as what the controller saw
  const bool enlarge = width > inset.cols;
  cv::resize(colour, resized, cv::Size(width, height), 0, 0, enlarge ? cv::INTER_NEAREST : cv::INTER_AREA);
  const cv::Rect target(frame.cols - margin - border - width, margin + border, width, height);
  cv::rectangle(frame, cv::Rect(target.x - border, target.y - border, width + 2 * border, height + 2 * border),
                kWhite, cv::FILLED);
  resized.copyTo(frame(target));
}

cv::Mat image_to_bgr(const Image& image, double max_depth) {
  if (image.width <= 0 || image.height <= 0 ||
      image.data.size() != static_cast<size_t>(image.width) * image.height * image.channels)
    throw InputError("image_to_bgr: the image size does not match its data");
  if (image.channels == 3) {
    cv::Mat rgb(image.height, image.width, CV_32FC3, const_cast<float*>(image.data.data()));
    cv::Mat bgr;
    rgb.convertTo(bgr, CV_8UC3, 255.0);
    cv::cvtColor(bgr, bgr, cv::COLOR_RGB2BGR);
    return bgr;
  }
  if (image.channels != 1)
    throw InputError("image_to_bgr: " + std::to_string(image.channels) + " channels (expected 1 or 3)");
  if (!(max_depth > 0)) throw InputError("image_to_bgr: max_depth must be positive");
  cv::Mat depth(image.height, image.width, CV_32FC1, const_cast<float*>(image.data.data()));
  cv::Mat near;
  // near is bright, max_depth and beyond is dark
  depth.convertTo(near, CV_8UC1, -255.0 / max_depth, 255.0);
  cv::Mat bgr;
  cv::applyColorMap(near, bgr, cv::COLORMAP_INFERNO);
  return bgr;
}

}  // namespace offroad
