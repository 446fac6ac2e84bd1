// The privileged height patch (terrain/height_patch.h): obstacles show as tall terrain wherever their
// footprint comes within half a sample spacing, so a fence thinner than the spacing is an unbroken line.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "terrain/height_patch.h"

namespace offroad {
namespace {

Terrain flat_with(const Obstacle& o) {
  Terrain t;
  Heightmap& h = t.heightmap;
  h.nx = h.ny = 61;
  h.cell = 1.0;
  h.x0 = h.y0 = -30.0;
  h.z.assign(static_cast<size_t>(h.nx) * h.ny, 0.0f);
  t.obstacles.push_back(o);
  return t;
}

Obstacle fence(double x, double y, double yaw) {
  Obstacle o;
  o.shape = Obstacle::Shape::box;
  o.kind = "fence";
  o.x = x;
  o.y = y;
  o.z = 0.65;
  o.yaw = yaw;
  o.size[0] = 8.0;   // half length
  o.size[1] = 0.06;  // half thickness: 0.12 m, the obstacles preset's
  o.size[2] = 0.65;
  return o;
}

// how many of the patch's columns (body-frame y) have a raised sample somewhere along x
int columns_seen(const HeightPatch& p) {
  int seen = 0;
  for (int j = 0; j < p.size; ++j) {
    bool any = false;
    for (int i = 0; i < p.size; ++i) any = any || p.heights[static_cast<size_t>(i) * p.size + j] > 1.0f;
    seen += any;
  }
  return seen;
}

TEST(HeightPatch, AThinFenceBetweenSamplesIsAnUnbrokenLine) {
  // a fence across the patch 0.5 m from the nearest sample row, square to the axes and at 30 deg
  for (const double yaw : {M_PI / 2, M_PI / 2 + M_PI / 6}) {
    const Terrain t = flat_with(fence(3.5, 0.0, yaw));
    const HeightPatch p = sample_height_patch(t, Pose2{0, 0, 0}, 0.0, 15, 1.0);
    // the fence spans about 14-16 m across the 15 m patch: every column sees it
    EXPECT_EQ(columns_seen(p), 15) << "yaw " << yaw;
    EXPECT_FLOAT_EQ(*std::max_element(p.heights.begin(), p.heights.end()), 1.3f);
  }
  // beyond half a spacing from every sample it does not show: 0.6 m past the patch's last row (x = 7)
  const HeightPatch far = sample_height_patch(flat_with(fence(7.66, 0.0, M_PI / 2)), Pose2{0, 0, 0}, 0.0, 15, 1.0);
  EXPECT_EQ(columns_seen(far), 0);
}

}  // namespace
}  // namespace offroad
