#include "episode/observation_stage.h"

#include "render/renderer.h"

namespace offroad {

ObservationStage::ObservationStage() = default;
ObservationStage::~ObservationStage() = default;

Renderer& ObservationStage::renderer(const World& world, int width, int height) {
  ThreadRenderer* slot;
  {
    // only the map is shared: each thread uses its own slot
    std::lock_guard lock(mutex_);
    slot = &renderers_[std::this_thread::get_id()];
  }
  if (!slot->renderer || slot->world_serial != world.serial() || slot->width != width || slot->height != height) {
    // the old one goes first: cheap when this thread rendered the terrain before (its GL cache)
    slot->renderer.reset();
    slot->renderer = std::make_unique<Renderer>(world.model(), width, height);
    slot->world_serial = world.serial();
    slot->width = width;
    slot->height = height;
  }
  return *slot->renderer;
}

Observation ObservationStage::observe(const World& world, const ObservationSpec& spec) {
  Observation obs = world.observe(spec);
  if (spec.depth || spec.rgb) {
    Renderer& r = renderer(world, spec.camera_width, spec.camera_height);
    if (spec.depth) obs.depth = r.depth(world.data(), spec.camera_width, spec.camera_height);
    if (spec.rgb) obs.rgb = r.rgb(world.data(), spec.camera_width, spec.camera_height);
  }
  return obs;
}

}  // namespace offroad
