#include "terrain/height_patch.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace offroad {

HeightPatch sample_height_patch(const Terrain& terrain, const Pose2& frame, double reference_z, int size,
                                double resolution) {
  const int n = std::max(size, 0);
  const double half = 0.5 * (n - 1) * resolution;
  // only obstacles whose footprint can reach the patch are tested per sample
  std::vector<const Obstacle*> near;
  for (const Obstacle& o : terrain.obstacles)
    if (o.footprint_distance(frame.x, frame.y) < half * M_SQRT2 + resolution) near.push_back(&o);
  HeightPatch patch;
  patch.size = n;
  patch.resolution = resolution;
  patch.heights.resize(static_cast<size_t>(n) * n);
  const Heightmap& hm = terrain.heightmap;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const Vec2 w = frame.to_world({i * resolution - half, j * resolution - half});
      double h = hm.height(w.x, w.y);
      // an obstacle counts where its footprint comes within half a sample spacing: a 0.12 m fence
      // between samples 1 m apart would otherwise show in only about one sample in eight along it,
      // and the teacher drove into fences it could not see (results/expert/README.md)
      for (const Obstacle* o : near)
        if (o->footprint_distance(w.x, w.y) <= 0.5 * resolution) h = std::max(h, o->top());
      patch.heights[static_cast<size_t>(i) * n + j] = static_cast<float>(h - reference_z);
    }
  }
  return patch;
}

}  // namespace offroad
