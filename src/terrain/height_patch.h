// The privileged height patch around a pose: exact terrain heights, obstacles counting as tall
// terrain at every sample their footprint comes within half a sample spacing of (so thin fences
// and walls show as unbroken lines). One function, used by World::observe (the teacher's observation) and by the teacher's
// rollout prior inside RL+MPPI (the same patch for a model state), so the two cannot differ.
#pragma once

#include "offroad/geometry.h"
#include "offroad/observation.h"
#include "offroad/terrain.h"

namespace offroad {

/// `size` x `size` samples `resolution` metres apart in `frame` (sample (i, j) at body-frame
/// x = (i - (size-1)/2) * resolution, y = (j - (size-1)/2) * resolution), heights minus `reference_z`.
HeightPatch sample_height_patch(const Terrain& terrain, const Pose2& frame, double reference_z, int size,
                                double resolution);

}  // namespace offroad
