#include "harness/video_episode.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>

#include <opencv2/core.hpp>

#include "core/paths.h"
#include "core/thread_pool.h"
#include "episode/episode_core.h"
#include "offroad/error.h"
#include "render/renderer.h"
#include "render/video.h"
#include "scenario/suite.h"
#include "terrain/generator.h"

namespace offroad {

namespace fs = std::filesystem;

namespace {

constexpr int kMaxWidth = 1280, kMaxHeight = 720;
// The forced depth inset, at about an observation's resolution (enlarged without smoothing); its
// render costs about as much as the terrain's geometry, whatever the size.
constexpr int kInsetWidth = 80, kInsetHeight = 60;
// The last picture, with the outcome banner, stays up this long so the ending can be read.
constexpr double kHoldSeconds = 1.0;

// Marker sizes and how much of the plan is drawn, per view: the top view shows 60 m of ground
// across its height, so its markers are drawn larger and only near the vehicle. The chase and
// onboard cameras look along the ground, where a fixed-size sphere is a blob near the camera and a
// dot 100 m away: waypoints grow with their distance from the vehicle, keeping their apparent size.
struct MarkerGeometry {
  double waypoint_radius;   // metres, at least
  double radius_per_metre;  // of distance from the vehicle
  double path_width;        // capsule radius, metres
  double reach;             // only plan points this close to the vehicle are drawn, metres
  double waypoint_spacing;  // waypoints closer than this (or 4 radii) to the previous one drawn are skipped
  double path_step;         // the predicted path is resampled this finely to follow the ground
};

MarkerGeometry marker_geometry(const std::string& view) {
  if (view == "top") return {0.9, 0.0, 0.3, 50.0, 3.0, 1.5};
  return {0.3, 0.015, 0.15, 120.0, 3.0, 1.0};
}

}  // namespace

SceneMarkers plan_markers(const World& world, const PlanView& plan, const std::string& view) {
  const MarkerGeometry geometry = marker_geometry(view);
  SceneMarkers m;
  m.path_width = geometry.path_width;
  const Heightmap& ground = world.terrain().heightmap;
  const Pose2 pose = world.state().pose;
  const Vec2 here = pose.position();
  const Vec2 heading{std::cos(pose.yaw), std::sin(pose.yaw)};
  auto lifted = [&](Vec2 p, double lift) {
    return SceneMarkers::Point{p.x, p.y, ground.height(p.x, p.y) + lift};
  };
  constexpr size_t kHalf = SceneMarkers::kCapacity / 2;
  bool any = false;
  Vec2 previous;
  for (const Vec2& p : plan.waypoints) {
    const double distance = (p - here).norm();
    if (distance > geometry.reach) continue;
    // waypoints behind the car were passed: from the chase camera they would loom in the foreground
    if ((p - here).dot(heading) <= 0) continue;
    const double radius = std::max(geometry.waypoint_radius, geometry.radius_per_metre * distance);
    if (any && (p - previous).norm() < std::max(geometry.waypoint_spacing, 4 * radius)) continue;
    m.waypoints.push_back({lifted(p, 0.8 * radius), radius});
    previous = p;
    any = true;
    if (m.waypoints.size() >= kHalf) break;
  }
  if (plan.predicted_path.empty()) return m;
  // from the vehicle along the prediction (a tracker's single look-ahead point becomes a line)
  std::vector<Vec2> points = {here};
  points.insert(points.end(), plan.predicted_path.begin(), plan.predicted_path.end());
  const Polyline line(std::move(points));
  const int steps = static_cast<int>(std::ceil(line.length() / geometry.path_step));
  for (int i = 0; i <= steps && m.path.size() <= kHalf; ++i) {
    const Vec2 p = line.point_at(std::min(i * geometry.path_step, line.length()));
    if ((p - here).norm() > geometry.reach) break;
    m.path.push_back(lifted(p, m.path_width + 0.15));
  }
  return m;
}

HudInfo hud_info(const World& world, const Action& action, const Controller& controller) {
  HudInfo hud;
  const VehicleState s = world.state();
  hud.time = s.time;
  hud.speed = s.speed;
  hud.steer = action.steer;
  hud.throttle = action.throttle;
  hud.completion = world.completion();
  hud.controller = controller.name();
  hud.route = world.route().id;
  hud.outcome = world.outcome() != Outcome::none ? outcome_name(world.outcome()) : "";
  return hud;
}

namespace {

// Draws one episode's pictures: the view with the plan markers, the depth inset and the HUD.
class EpisodePainter {
 public:
  explicit EpisodePainter(const VideoStyle& style) : style_(style) {}

  cv::Mat paint(const World& world, const Observation& observation, const Action& action,
                const Controller& controller) {
    if (!renderer_) renderer_ = std::make_unique<Renderer>(world.model(), style_.width, style_.height);
    SceneMarkers markers;
    if (style_.draw_plan) markers = plan_markers(world, controller.plan_view(), style_.view);
    picture_ = renderer_->frame(world.data(), style_.width, style_.height, style_.view,
                                style_.draw_plan ? &markers : nullptr);
    if (style_.view != "onboard") {
      // what a camera-based controller saw this step costs nothing more to show
      if (style_.inset == "auto" && observation.depth.width > 0)
        draw_inset(picture_, image_to_bgr(observation.depth));
      else if (style_.inset == "auto" && observation.rgb.width > 0)
        draw_inset(picture_, image_to_bgr(observation.rgb));
      else if (style_.inset == "depth")
        draw_inset(picture_, image_to_bgr(renderer_->depth(world.data(), kInsetWidth, kInsetHeight)));
    }
    hud_ = hud_info(world, action, controller);
    cv::Mat frame = picture_.clone();
    draw_hud(frame, hud_);
    return frame;
  }

  bool painted() const { return !picture_.empty(); }

  /// The last picture with the episode's outcome on the HUD.
  cv::Mat final_frame(const EpisodeRecord& record) const {
    cv::Mat frame = picture_.clone();
    HudInfo hud = hud_;
    hud.outcome = outcome_name(record.outcome);
    hud.completion = record.completion;
    draw_hud(frame, hud);
    return frame;
  }

 private:
  VideoStyle style_;
  std::unique_ptr<Renderer> renderer_;
  cv::Mat picture_;  // the last view without the HUD
  HudInfo hud_;
};

// One video's progress on stderr in `offroad eval`'s style: a line at each tenth of the route's time
// limit, which bounds the episode, so a long render is never silent and a log gets at most nine
// lines per video (the outcome is the caller's own line).
class RenderProgress {
 public:
  RenderProgress(bool enabled, std::string what, double time_limit)
      : enabled_(enabled), what_(std::move(what)), limit_(time_limit), start_(std::chrono::steady_clock::now()) {}

  void frame(double time) {
    ++frames_;
    if (!enabled_ || !(limit_ > 0) || !(time > 0)) return;
    // steps accumulate 0.1 s in floating point: 2.9999999 s of 30 is a tenth
    const int tenth = static_cast<int>(std::floor(10.0 * time / limit_ + 1e-6));
    if (tenth <= reported_ || tenth >= 10) return;
    reported_ = tenth;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    std::fprintf(stderr, "[%d%%] %s: %.1f of %.0f s simulated, %d frames  eta %.0fs\n", 10 * tenth, what_.c_str(),
                 time, limit_, frames_, elapsed / time * (limit_ - time));
  }

 private:
  bool enabled_;
  std::string what_;
  double limit_;
  std::chrono::steady_clock::time_point start_;
  int frames_ = 0, reported_ = 0;
};

std::string episode_label(const std::string& controller, const Route& route, uint64_t seed) {
  return controller + " " + route.id + " seed " + std::to_string(seed);
}

// Runs one episode, handing each painted frame and its simulated time to `sink`; the last frame
// carries the outcome.
EpisodeRecord paint_episode(const Route& route, const std::string& suite, const std::string& controller_name,
                            const nlohmann::json& controller_config, uint64_t seed, const EpisodeOptions& options,
                            const VideoStyle& style, const ControllerRegistry& registry,
                            const std::function<void(cv::Mat, double)>& sink) {
  std::shared_ptr<Controller> controller = registry.create(controller_name, controller_config);
  auto terrain = std::make_shared<const Terrain>(generate_terrain(route.terrain));
  EpisodePainter painter(style);
  auto observer = [&](const World& world, const Observation& observation, const Action& action,
                      const Controller& c) { sink(painter.paint(world, observation, action, c), world.time()); };
  EpisodeRecord record = run_episode(route, terrain, controller, seed, options, observer);
  record.suite = suite;
  if (!painter.painted()) {
    // the controller failed before the first step: show the start, so the video is not empty
    EpisodeCore start;
    start.start(std::make_unique<World>(route, terrain, options.world), seed);
    painter.paint(start.world(), Observation{}, Action{}, *controller);
  }
  sink(painter.final_frame(record), record.duration_s);
  return record;
}

int hold_frames(double fps) { return std::max(1, static_cast<int>(std::lround(kHoldSeconds * fps))); }

void check_output(const fs::path& out) {
  if (out.extension() != ".mp4") throw InputError(out.string() + ": the video file must end in .mp4");
}

// Frames from one episode's thread to the thread composing the comparison, at most kDepth ahead.
class FrameQueue {
 public:
  void push(cv::Mat frame) {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [&] { return frames_.size() < kDepth || abandoned_; });
    if (abandoned_) return;
    frames_.push_back(std::move(frame));
    changed_.notify_all();
  }
  /// The producer is done (normally or not).
  void finish() {
    std::lock_guard lock(mutex_);
    finished_ = true;
    changed_.notify_all();
  }
  /// The consumer gave up: pushes stop blocking and are dropped.
  void abandon() {
    std::lock_guard lock(mutex_);
    abandoned_ = true;
    changed_.notify_all();
  }
  /// The next frame; false once the producer finished and everything was taken.
  bool pop(cv::Mat& frame) {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [&] { return !frames_.empty() || finished_; });
    if (frames_.empty()) return false;
    frame = std::move(frames_.front());
    frames_.pop_front();
    changed_.notify_all();
    return true;
  }

 private:
  static constexpr size_t kDepth = 8;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<cv::Mat> frames_;
  bool finished_ = false, abandoned_ = false;
};

std::string file_safe(const std::string& s) {
  std::string out = s;
  for (char& c : out)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.') c = '_';
  return out;
}

}  // namespace

const std::vector<std::string>& video_views() {
  static const std::vector<std::string> views = {"chase", "onboard", "top"};
  return views;
}

void check_video_style(const VideoStyle& style) {
  const auto& views = video_views();
  if (std::find(views.begin(), views.end(), style.view) == views.end())
    throw InputError("--view \"" + style.view + "\": expected one of chase, onboard, top");
  if (style.inset != "auto" && style.inset != "depth" && style.inset != "none")
    throw InputError("--inset \"" + style.inset + "\": expected auto, depth or none");
  if (style.width < 64 || style.height < 64 || style.width > kMaxWidth || style.height > kMaxHeight ||
      style.width % 2 || style.height % 2)
    throw InputError("video size " + std::to_string(style.width) + "x" + std::to_string(style.height) +
                     " must be even and within [64x64, 1280x720]");
}

EpisodeRecord render_episode_video(const VideoConfig& config, const ControllerRegistry& registry) {
  check_video_style(config.style);
  check_output(config.out);
  registry.create(config.controller, config.controller_config);  // bad input fails before any file
  const double fps = 1.0 / config.episode.world.control_dt;
  VideoWriter writer(config.out, config.style.width, config.style.height, fps);
  RenderProgress progress(config.progress, episode_label(config.controller, config.route, config.seed),
                          config.route.time_limit_s);
  cv::Mat last;
  EpisodeRecord record = paint_episode(config.route, config.suite, config.controller, config.controller_config,
                                       config.seed, config.episode, config.style, registry,
                                       [&](cv::Mat frame, double time) {
                                         writer.write(frame);
                                         last = std::move(frame);
                                         progress.frame(time);
                                       });
  for (int i = 1; i < hold_frames(fps); ++i) writer.write(last);
  writer.close();
  return record;
}

std::vector<EpisodeRecord> render_comparison_video(const VideoConfig& config, const ComparedController& left,
                                                   const ComparedController& right,
                                                   const ControllerRegistry& registry) {
  check_video_style(config.style);
  check_output(config.out);
  const ComparedController sides[2] = {left, right};
  for (const auto& side : sides) registry.create(side.name, side.config);
  const double fps = 1.0 / config.episode.world.control_dt;
  const int w = config.style.width, h = config.style.height;
  VideoWriter writer(config.out, 2 * w, h, fps);

  FrameQueue queues[2];
  std::vector<EpisodeRecord> records(2);
  ThreadPool pool(3);  // two episodes and the compositor, all at once
  pool.parallel_for(3, [&](size_t index, int) {
    if (index < 2) {
      RenderProgress progress(config.progress, episode_label(sides[index].name, config.route, config.seed),
                              config.route.time_limit_s);
      try {
        records[index] = paint_episode(config.route, config.suite, sides[index].name, sides[index].config,
                                       config.seed, config.episode, config.style, registry,
                                       [&](cv::Mat frame, double time) {
                                         queues[index].push(std::move(frame));
                                         progress.frame(time);
                                       });
      } catch (...) {
        queues[index].finish();
        throw;
      }
      queues[index].finish();
      return;
    }
    try {
      cv::Mat latest[2] = {cv::Mat(h, w, CV_8UC3, cv::Scalar::all(0)), cv::Mat(h, w, CV_8UC3, cv::Scalar::all(0))};
      cv::Mat both;
      for (;;) {
        bool any = false;
        for (int k = 0; k < 2; ++k) any = queues[k].pop(latest[k]) || any;
        if (!any) break;
        cv::hconcat(latest[0], latest[1], both);
        writer.write(both);
      }
      for (int i = 1; i < hold_frames(fps) && !both.empty(); ++i) writer.write(both);
    } catch (...) {
      for (auto& q : queues) q.abandon();
      throw;
    }
  });
  writer.close();
  return records;
}

VideoSelection video_selection_from_name(const std::string& name) {
  if (name == "all") return VideoSelection::all;
  if (name == "failures") return VideoSelection::failures;
  throw InputError("--videos-of \"" + name + "\": expected all or failures");
}

std::vector<fs::path> render_evaluation_videos(const EvalConfig& config, const EvalResult& result, const fs::path& dir,
                                               VideoSelection which, const VideoStyle& style,
                                               const ControllerRegistry& registry) {
  check_video_style(style);
  const Suite suite = load_suite(config.suite);
  std::vector<const EpisodeRecord*> chosen;
  for (const auto& r : result.records)
    if (which == VideoSelection::all || r.outcome != Outcome::success) chosen.push_back(&r);
  std::error_code error;
  fs::create_directories(dir, error);
  if (error) throw InputError("--videos " + dir.string() + ": cannot create the folder: " + error.message());

  std::vector<fs::path> files(chosen.size());
  nlohmann::json index = nlohmann::json::array();
  std::vector<nlohmann::json> entries(chosen.size());
  std::mutex mutex;
  size_t finished = 0;
  const auto start = std::chrono::steady_clock::now();
  ThreadPool pool(std::max(1, config.jobs));
  pool.parallel_for(chosen.size(), [&](size_t i, int) {
    const EpisodeRecord& evaluated = *chosen[i];
    VideoConfig video;
    video.controller = config.controller;
    video.controller_config = config.controller_config;
    video.suite = suite.name;
    video.route = suite.routes.at(evaluated.route_index);
    video.seed = evaluated.seed;
    video.style = style;
    video.episode = config.episode;
    video.out = dir / (file_safe(evaluated.route) + "-seed" + std::to_string(evaluated.seed) + ".mp4");
    // a line per finished video, as the evaluation gives per episode: several render at once
    video.progress = false;
    const EpisodeRecord again = render_episode_video(video, registry);
    // the same seed gives the same episode unless the controller depends on wall-clock time
    if (again.outcome != evaluated.outcome)
      std::fprintf(stderr, "offroad: warning: the video of %s seed %llu ended %s, the evaluated episode %s\n",
                   evaluated.route.c_str(), static_cast<unsigned long long>(evaluated.seed),
                   outcome_name(again.outcome), outcome_name(evaluated.outcome));
    files[i] = video.out;
    entries[i] = {{"file", video.out.filename().string()},
                  {"route", evaluated.route},
                  {"seed", evaluated.seed},
                  {"outcome", outcome_name(evaluated.outcome)},
                  {"video_outcome", outcome_name(again.outcome)},
                  {"completion", evaluated.completion}};
    if (!config.progress) return;
    std::lock_guard lock(mutex);
    ++finished;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::fprintf(stderr, "[%zu/%zu] video %s: %s (completion %.2f) -> %s  eta %.0fs\n", finished, chosen.size(),
                 episode_label(config.controller, video.route, video.seed).c_str(), outcome_name(again.outcome),
                 again.completion, video.out.string().c_str(), elapsed / finished * (chosen.size() - finished));
  });
  for (auto& e : entries) index.push_back(std::move(e));
  write_file_atomic(dir / "videos.json", nlohmann::json{{"controller", config.controller},
                                                        {"suite", suite.name},
                                                        {"view", style.view},
                                                        {"selection", which == VideoSelection::all ? "all" : "failures"},
                                                        {"videos", index}}
                                                 .dump(2) + "\n");
  return files;
}

}  // namespace offroad
