#include "scenario/seed_audit.h"

#include <map>
#include <utility>

#include "scenario/suite.h"

namespace offroad {

std::string SharedSeed::describe() const {
  return kind + " " + std::to_string(seed) + ": " + first + " (" + first_route + ") and " + second + " (" +
         second_route + ")";
}

SeedSource suite_seed_source(const Suite& suite) {
  SeedSource source{"suite " + suite.name, {}};
  for (const Route& r : suite.routes)
    source.uses.push_back({r.id, r.terrain.preset, r.terrain.seed, suite_route_seed(r.terrain.seed)});
  return source;
}

std::vector<SharedSeed> shared_seeds(const std::vector<SeedSource>& sources) {
  std::vector<SharedSeed> shared;
  const std::pair<const char*, uint64_t SeedUse::*> kinds[] = {{"terrain seed", &SeedUse::terrain_seed},
                                                               {"route seed", &SeedUse::route_seed}};
  for (const auto& [kind, member] : kinds) {
    // seed -> the first (source, route) that uses it; a later source using it is a clash
    std::map<uint64_t, std::pair<size_t, const SeedUse*>> first_use;
    for (size_t s = 0; s < sources.size(); ++s) {
      std::map<uint64_t, const SeedUse*> clashes;  // one report per seed and pair of sources
      for (const SeedUse& use : sources[s].uses) {
        const auto [it, inserted] = first_use.emplace(use.*member, std::make_pair(s, &use));
        if (!inserted && it->second.first != s) clashes.emplace(use.*member, &use);
      }
      for (const auto& [seed, use] : clashes) {
        const auto& [other, other_use] = first_use.at(seed);
        shared.push_back({kind, seed, sources[other].name, other_use->route, sources[s].name, use->route});
      }
    }
  }
  return shared;
}

}  // namespace offroad
