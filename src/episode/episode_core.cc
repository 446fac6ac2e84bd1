#include "episode/episode_core.h"

#include "offroad/error.h"

namespace offroad {

void EpisodeCore::start(std::unique_ptr<World> world, uint64_t seed) {
  OFFROAD_CHECK(world, "EpisodeCore::start without a World");
  world_ = std::move(world);
  world_->reset(seed);
}

EpisodeContext EpisodeCore::context(uint64_t seed) const {
  EpisodeContext context;
  context.route = &world_->route();
  context.terrain = &world_->terrain();
  context.vehicle = world_->vehicle_info();
  context.control_dt = world_->options().control_dt;
  context.seed = seed;
  return context;
}

}  // namespace offroad
