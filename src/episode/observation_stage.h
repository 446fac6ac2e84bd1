// The observation stage: what an ObservationSpec asks for, made from a World and, for the camera
// images, a Renderer. Evaluation episodes, the training envs and the videos all observe through it,
// so a policy is evaluated on exactly the observations it was trained on.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include "offroad/observation.h"
#include "sim/world.h"

namespace offroad {

class DepthRaycaster;
class Renderer;

class ObservationStage {
 public:
  ObservationStage();
  ~ObservationStage();
  ObservationStage(const ObservationStage&) = delete;
  ObservationStage& operator=(const ObservationStage&) = delete;

  /// world.observe(spec) plus the depth and rgb images the spec asks for, at its camera size.
  /// The depth frame comes from the source world.options().depth_source names: a DepthRaycaster
  /// (no GL) or the OSMesa Renderer; rgb always from the Renderer.
  /// Thread-safe; the images come from a Renderer of the calling thread, since a Renderer is bound
  /// to its thread (its GL objects come from that thread's cache, so a terrain the thread rendered
  /// before costs no upload). Renderer and ray caster are made on a thread's first observation of a
  /// World that needs them and kept while that thread observes the same World (World::serial) at
  /// the same size.
  Observation observe(const World& world, const ObservationSpec& spec);

 private:
  struct ThreadRenderer {
    uint64_t world_serial = 0;
    int width = 0, height = 0;
    std::unique_ptr<Renderer> renderer;
    std::unique_ptr<DepthRaycaster> raycaster;
  };
  // The calling thread's slot, emptied when it was bound to another World or size.
  ThreadRenderer& slot(const World& world, int width, int height);

  std::mutex mutex_;
  std::map<std::thread::id, ThreadRenderer> renderers_;
};

}  // namespace offroad
