// Held-out checks on seeds: which terrain seeds and route-drawing seeds each source of routes (a
// suite, a training profile) uses, and the seeds two sources share. A route is fixed by its
// terrain (preset and seed), the seed of the stream that drew it and the route options, so two
// sources that share neither kind of seed share no route and no terrain.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "offroad/scenario.h"

namespace offroad {

/// One route's seeds: the terrain it lies on and the random stream that drew it.
struct SeedUse {
  std::string route;  ///< the route's id (for a training profile's random routes, the terrain's index)
  std::string preset;
  uint64_t terrain_seed = 0;
  uint64_t route_seed = 0;
};

/// The seeds one source of routes draws from; several routes of one source may share a terrain.
struct SeedSource {
  std::string name;  ///< e.g. "suite hybrid-test", "training profile full"
  std::vector<SeedUse> uses;
};

/// A seed found in two different sources.
struct SharedSeed {
  std::string kind;  ///< "terrain seed" or "route seed"
  uint64_t seed = 0;
  std::string first, first_route, second, second_route;
  /// "terrain seed 3004: suite hybrid (hybrid-03) and suite train (train-12)".
  std::string describe() const;
};

/// The seeds of a generated suite's routes: each route's terrain seed, and the stream seed the
/// generator derives from it (suite_route_seed).
SeedSource suite_seed_source(const Suite& suite);

/// Every terrain seed and every route seed that two different sources share (a terrain seed of
/// one source equal to a terrain seed of another, likewise for route seeds), each pair once, in
/// the order of the sources. Empty: the sources are disjoint.
std::vector<SharedSeed> shared_seeds(const std::vector<SeedSource>& sources);

}  // namespace offroad
