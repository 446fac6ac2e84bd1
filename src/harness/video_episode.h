// `offroad render`: one episode rendered to an H.264 MP4 from the chase camera, with a HUD and the
// onboard view inset.
#pragma once

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "harness/episode.h"
#include "offroad/registry.h"

namespace offroad {

struct VideoConfig {
  std::string controller;
  nlohmann::json controller_config = nlohmann::json::object();
  std::string suite;
  Route route;
  uint64_t seed = 0;
  std::filesystem::path out;
  int width = 640;
  int height = 360;
  EpisodeOptions episode;
};

/// Runs the episode and writes the video; returns the episode's record.
EpisodeRecord render_episode_video(const VideoConfig& config, const ControllerRegistry& registry);

}  // namespace offroad
