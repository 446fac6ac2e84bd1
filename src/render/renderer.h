// Off-screen rendering with OSMesa: onboard camera observations and video frames, no display.
//
// One OSMesa context per thread (created on first use); a Renderer is bound to one mjModel and may be
// used only on the thread that created it.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>
#include <opencv2/core.hpp>

#include "offroad/observation.h"

namespace offroad {

/// The one geom group the observation frames (depth and rgb) draw: the terrain's visual heightfield
/// and the obstacles; the vehicle's own visuals (group 2) and collision-only geoms (3) are not drawn.
inline constexpr int kObservationGeomGroup = 0;

struct CameraOptions {
  int width = 64;
  int height = 64;
};

/// The OpenGL implementation rendering on this thread, e.g. "llvmpipe (LLVM 15.0.6, 256 bits), 4.5 (Compatibility
/// Profile) Mesa 22.3.6", for run records; creates the thread's context if needed.
std::string render_backend();

/// Things drawn into a video frame that are not part of the model: what a controller plans.
/// Points are in the world frame, z included (callers lift them a little above the terrain).
struct SceneMarkers {
  struct Point {
    double x = 0, y = 0, z = 0;
  };
  struct Waypoint {
    Point centre;
    double radius = 0.45;  ///< metres
  };
  std::vector<Waypoint> waypoints;  ///< drawn as spheres
  std::vector<Point> path;          ///< a polyline drawn as a chain of thin capsules
  double path_width = 0.12;         ///< capsule radius, metres
  /// At most this many marker geoms fit in one frame; further waypoints and segments are dropped.
  static constexpr int kCapacity = 512;
};

class Renderer {
 public:
  /// Binds to `model` (uploads its meshes and heightfields to this thread's context).
  /// `max_width` x `max_height` bounds every image this renderer will produce.
  Renderer(const mjModel* model, int max_width, int max_height);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Depth in metres along the optical axis from the named camera (default: the vehicle's "onboard"),
  /// lighting, shadows and anti-aliasing off. Image rows run top to bottom.
  Image depth(const mjData* data, int width, int height, const std::string& camera = "onboard");
  /// Colour image from the named camera in [0, 1], 3 channels.
  Image rgb(const mjData* data, int width, int height, const std::string& camera = "onboard");
  /// Re-uploads heightfield `hfield_id` after the model's hfield_data changed (heightfields are
  /// otherwise uploaded once, at the first render). Throws InputError for an unknown id.
  void refresh_heightfield(int hfield_id);

  /// A BGR 8-bit frame for video from the named camera ("chase", "onboard", or "top"), with
  /// `markers` (if given) drawn into the scene: lit and shadowed like the model, never culled.
  /// "onboard" draws what the observations from that camera draw (not the vehicle's own body);
  /// "top" is lit as a hillshade map (one low sun from the north-west) so relief reads from above.
  cv::Mat frame(const mjData* data, int width, int height, const std::string& camera,
                const SceneMarkers* markers = nullptr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace offroad
