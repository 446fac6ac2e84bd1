// Episode videos: `offroad render` (one controller, or two side by side with --compare) and
// `offroad eval --videos`. H.264 MP4 from a chase, onboard or top-down view, with a HUD, the onboard
// depth inset, and the controller's waypoints and predicted path drawn into the scene.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "harness/episode.h"
#include "harness/evaluation.h"
#include "offroad/registry.h"
#include "render/renderer.h"
#include "render/video.h"

namespace offroad {

/// How episodes are drawn.
struct VideoStyle {
  std::string view = "chase";  ///< "chase", "onboard" or "top"
  int width = 640;             ///< of one episode's picture
  int height = 360;
  bool draw_plan = true;       ///< the controller's plan_view(): waypoints and predicted path
  /// The picture top-right (never in the onboard view): "auto" shows the camera observation the
  /// controller asked for (depth or rgb; nothing for controllers without a camera), "depth" renders
  /// the onboard depth image for any controller (an extra render per frame), "none".
  std::string inset = "auto";
};

/// What of `plan` a frame of `view` draws: the waypoints within reach that lie ahead of the vehicle
/// (passed ones are left out), sized to read at their distance, and the predicted path from the
/// vehicle, each point lifted above the ground.
SceneMarkers plan_markers(const World& world, const PlanView& plan, const std::string& view);
/// The HUD of the step `world` just took with `action`; its completion is the episode's metric.
HudInfo hud_info(const World& world, const Action& action, const Controller& controller);

/// The views VideoStyle::view accepts.
const std::vector<std::string>& video_views();
/// Throws InputError naming the bad field (view, inset, size) of `style`.
void check_video_style(const VideoStyle& style);

struct VideoConfig {
  std::string controller;
  nlohmann::json controller_config = nlohmann::json::object();
  std::string suite;
  Route route;
  uint64_t seed = 0;
  std::filesystem::path out;
  VideoStyle style;
  EpisodeOptions episode;
  /// Progress lines on stderr, at each tenth of the route's time limit (the episode's longest).
  bool progress = true;
};

/// Runs the episode and writes the video; returns the episode's record.
EpisodeRecord render_episode_video(const VideoConfig& config, const ControllerRegistry& registry);

/// One side of a comparison video.
struct ComparedController {
  std::string name;
  nlohmann::json config = nlohmann::json::object();
};

/// Runs both controllers on `config.route` with the same seed, concurrently, and writes one video
/// with their pictures side by side (2 * style.width wide); `config.controller` is ignored. A side
/// whose episode ended holds its last picture until the other ends. Returns both records.
std::vector<EpisodeRecord> render_comparison_video(const VideoConfig& config, const ComparedController& left,
                                                   const ComparedController& right,
                                                   const ControllerRegistry& registry);

/// Which evaluated episodes get a video.
enum class VideoSelection { all, failures };
/// Parses "all" or "failures"; throws InputError naming the value otherwise.
VideoSelection video_selection_from_name(const std::string& name);

/// Re-runs the selected episodes of a finished evaluation (same route, seed, controller and
/// configuration, so the same episode) with rendering, `config.jobs` at a time, into
/// `dir`/<route>-seed<seed>.mp4, and writes `dir`/videos.json indexing them. Returns the files.
std::vector<std::filesystem::path> render_evaluation_videos(const EvalConfig& config, const EvalResult& result,
                                                            const std::filesystem::path& dir, VideoSelection which,
                                                            const VideoStyle& style,
                                                            const ControllerRegistry& registry);

}  // namespace offroad
