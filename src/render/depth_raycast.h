// Depth frames by exact CPU ray casting: the onboard camera's depth image without OpenGL.
//
// One ray per pixel, through the pixel centre with the projection MuJoCo 2.2.2's renderer uses
// (mjv_updateCamera's frustum, glFrustum over the viewport's aspect), against what the observation
// frames of Renderer::depth draw: the group-kObservationGeomGroup geoms that are opaque (alpha >=
// 0.995), heightfields as the triangles mjr_uploadHField makes of them, the other primitives exactly
// (mju_rayGeom), with back faces culled as the observation frames cull them. The depth is along the
// optical axis, the far plane where nothing is hit. docs/rendering.md gives the measured difference
// from the OSMesa frame.
#pragma once

#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "offroad/observation.h"

namespace offroad {

class DepthRaycaster {
 public:
  /// Binds to `model` (kept by pointer; it must outlive the caster): finds the geoms the
  /// observation frames draw and bounds the heights of their heightfields' cells.
  explicit DepthRaycaster(const mjModel* model);

  /// Depth in metres along the optical axis from the named camera, rows top to bottom, as
  /// Renderer::depth renders it from the same mjData. A pure function of the model and `data`:
  /// thread-safe, no GL context. Throws InputError for an unknown camera or a size below 1 x 1.
  Image depth(const mjData* data, int width, int height, const std::string& camera = "onboard") const;

  /// Recomputes the cell bounds of heightfield `hfield_id` after the model's hfield_data changed
  /// (the counterpart of Renderer::refresh_heightfield). Throws InputError for an unknown id.
  void refresh_heightfield(int hfield_id);

  /// A heightfield drawn by the observation frames, with the height bounds its traversal uses.
  struct Heightfield {
    int geom = -1;
    int hfield = -1;
    int nrow = 0, ncol = 0;
    /// Highest and lowest rendered height (metres above the geom's frame) per cell, row-major over
    /// (nrow - 1) x (ncol - 1), and per block of kBlock x kBlock cells.
    std::vector<float> cell_max, block_max;
    int block_rows = 0, block_cols = 0;
    float min_height = 0, max_height = 0;
  };
  /// Cells per side of a traversal block.
  static constexpr int kBlock = 4;

 private:
  void bound_heightfield(Heightfield& field) const;

  const mjModel* model_;
  std::vector<Heightfield> heightfields_;
  std::vector<int> primitives_;  ///< the other drawn geoms
};

}  // namespace offroad
