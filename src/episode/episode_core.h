// The episode core: one vehicle's episode on a World, as evaluation (harness/episode.h), the
// training envs (learning/driving_env.h) and the videos (harness/video_episode.h) run it. They
// differ in what they do around a step (a controller and its record; a reward; a painted frame),
// not in how the World is started, stepped and observed, which is here once.
#pragma once

#include <cstdint>
#include <memory>

#include "episode/observation_stage.h"
#include "offroad/controller.h"
#include "sim/world.h"

namespace offroad {

class EpisodeCore {
 public:
  /// Starts an episode on `world` (owned until the next start() or release_world()): resets it
  /// with `seed`, the vehicle at rest at the route's start.
  void start(std::unique_ptr<World> world, uint64_t seed);
  /// Hands the World back (e.g. to a pool that keeps built Worlds); the core has none after it.
  std::unique_ptr<World> release_world() { return std::move(world_); }

  bool started() const { return world_ != nullptr; }
  /// The current episode's World. Only after start().
  World& world() { return *world_; }
  const World& world() const { return *world_; }

  /// What a controller (or an observer standing in for one) is reset with: the route and terrain
  /// of the World, the vehicle's facts and the control period, and `seed` for its random streams.
  EpisodeContext context(uint64_t seed) const;
  /// The current state as `spec` asks for it (the observation stage).
  Observation observe(const ObservationSpec& spec) { return stage_.observe(*world_, spec); }
  /// One control step. `action` is inside the action contract (what Controller::act returns, or
  /// clamp_action's output): nothing here re-checks or re-clamps it.
  StepResult step(const Action& action) { return world_->step(action); }

 private:
  std::unique_ptr<World> world_;
  ObservationStage stage_;
};

}  // namespace offroad
