#include "harness/video_episode.h"

#include <memory>

#include "offroad/error.h"
#include "render/renderer.h"
#include "render/video.h"
#include "terrain/generator.h"

namespace offroad {

EpisodeRecord render_episode_video(const VideoConfig& config, const ControllerRegistry& registry) {
  if (config.width < 64 || config.height < 64 || config.width > 1280 || config.height > 720)
    throw InputError("video size " + std::to_string(config.width) + "x" + std::to_string(config.height) +
                     " out of range [64x64, 1280x720]");
  if (config.out.extension() != ".mp4") throw InputError(config.out.string() + ": the video file must end in .mp4");
  auto controller = registry.create(config.controller, config.controller_config);
  auto terrain = std::make_shared<const Terrain>(generate_terrain(config.route.terrain));

  const double fps = 1.0 / config.episode.world.control_dt;
  VideoWriter writer(config.out, config.width, config.height, fps);
  std::unique_ptr<Renderer> renderer;
  const int inset_w = config.width * 3 / 10, inset_h = inset_w * 3 / 4;
  auto observer = [&](const World& world, const Observation&, const Action& action, const Controller& c) {
    if (!renderer) renderer = std::make_unique<Renderer>(world.model(), config.width, config.height);
    cv::Mat frame = renderer->frame(world.data(), config.width, config.height, "chase");
    // the inset is what a camera-based student sees: the onboard depth observation
    draw_inset(frame, image_to_bgr(renderer->depth(world.data(), inset_w, inset_h)));
    const VehicleState s = world.state();
    HudInfo hud;
    hud.time = s.time;
    hud.speed = s.speed;
    hud.steer = action.steer;
    hud.throttle = action.throttle;
    hud.progress = world.route().length() > 0 ? world.max_progress() / world.route().length() : 0.0;
    hud.controller = c.name();
    hud.route = world.route().id;
    if (world.outcome() != Outcome::none) hud.outcome = outcome_name(world.outcome());
    draw_hud(frame, hud);
    writer.write(frame);
    // hold the last frame for a second so the outcome can be read
    if (world.outcome() != Outcome::none)
      for (int i = 0; i < static_cast<int>(fps); ++i) writer.write(frame);
  };
  EpisodeRecord record = run_episode(config.route, terrain, *controller, config.seed, config.episode, observer);
  record.suite = config.suite;
  writer.close();
  return record;
}

}  // namespace offroad
