#include "episode/observation_stage.h"

#include "render/depth_raycast.h"
#include "render/renderer.h"

namespace offroad {

ObservationStage::ObservationStage() = default;
ObservationStage::~ObservationStage() = default;

ObservationStage::ThreadRenderer& ObservationStage::slot(const World& world, int width, int height) {
  ThreadRenderer* slot;
  {
    // only the map is shared: each thread uses its own slot
    std::lock_guard lock(mutex_);
    slot = &renderers_[std::this_thread::get_id()];
  }
  if (slot->world_serial != world.serial() || slot->width != width || slot->height != height) {
    // the old ones go first: cheap when this thread rendered the terrain before (its GL cache)
    slot->renderer.reset();
    slot->raycaster.reset();
    slot->world_serial = world.serial();
    slot->width = width;
    slot->height = height;
  }
  return *slot;
}

Observation ObservationStage::observe(const World& world, const ObservationSpec& spec) {
  Observation obs = world.observe(spec);
  if (!spec.depth && !spec.rgb) return obs;
  const int w = spec.camera_width, h = spec.camera_height;
  ThreadRenderer& s = slot(world, w, h);
  const bool raycast = world.options().depth_source == DepthSource::raycast;
  if ((spec.depth && !raycast) || spec.rgb) {
    if (!s.renderer) s.renderer = std::make_unique<Renderer>(world.model(), w, h);
  }
  if (spec.depth && raycast) {
    if (!s.raycaster) s.raycaster = std::make_unique<DepthRaycaster>(world.model());
    obs.depth = s.raycaster->depth(world.data(), w, h);
  } else if (spec.depth) {
    obs.depth = s.renderer->depth(world.data(), w, h);
  }
  if (spec.rgb) obs.rgb = s.renderer->rgb(world.data(), w, h);
  return obs;
}

}  // namespace offroad
