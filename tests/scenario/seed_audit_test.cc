// Held-out checks: no terrain seed and no route seed is shared between any source of training
// routes (every training profile) and any test or validation suite, nor between those suites; and
// the check itself finds a shared seed when one is planted.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "learning/training_options.h"
#include "scenario/seed_audit.h"
#include "scenario/suite.h"

namespace offroad {
namespace {

// Every bundled suite but the training one: the paper view, the large test suites, validation.
std::vector<SeedSource> held_out_sources() {
  std::vector<SeedSource> sources;
  for (const auto& name : suite_names())
    if (name != "train") sources.push_back(suite_seed_source(load_suite(name)));
  return sources;
}

std::string described(const std::vector<SharedSeed>& shared) {
  std::string text;
  for (const SharedSeed& s : shared) text += s.describe() + "\n";
  return text;
}

TEST(HeldOut, TheHeldOutSuitesShareNoSeedWithEachOther) {
  const std::vector<SeedSource> sources = held_out_sources();
  ASSERT_GE(sources.size(), 8u);  // slopes, obstacles, hybrid, the three -test suites, the two validation suites
  EXPECT_EQ(described(shared_seeds(sources)), "");
}

TEST(HeldOut, NoTrainingProfileSharesASeedWithAHeldOutSuite) {
  for (const auto& profile : learning::train_profile_names()) {
    SCOPED_TRACE(profile);
    std::vector<SeedSource> sources = {learning::profile_seed_source(learning::train_profile(profile))};
    ASSERT_FALSE(sources[0].uses.empty());
    for (SeedSource& s : held_out_sources()) sources.push_back(std::move(s));
    EXPECT_EQ(described(shared_seeds(sources)), "");
  }
  // the full profile's sources are the train suite and ten random hybrid terrains
  const SeedSource full = learning::profile_seed_source(learning::train_profile("full"));
  EXPECT_EQ(full.uses.size(), load_suite("train").routes.size() + 10);
}

TEST(HeldOut, HeldOutRoutesAvoidTheOnePresetThatIgnoresItsSeed) {
  // flat terrain is the same for every seed (the quick profile trains on it), so distinct seeds
  // would not make a flat test route held out
  for (const SeedSource& source : held_out_sources())
    for (const SeedUse& use : source.uses) EXPECT_NE(use.preset, "flat") << source.name << " " << use.route;
}

TEST(SharedSeeds, FindsATerrainOrRouteSeedThatTwoSourcesShare) {
  const std::vector<SeedSource> sources = {
      {"a", {{"a-1", "hybrid", 5, 50}, {"a-2", "hybrid", 7, 70}, {"a-3", "hybrid", 7, 71}}},
      {"b", {{"b-1", "slopes", 5, 51}}},
      {"c", {{"c-1", "slopes", 6, 50}, {"c-2", "slopes", 6, 50}}}};
  const std::vector<SharedSeed> shared = shared_seeds(sources);
  // a's terrain 7 twice and c's route seed 50 twice stay within one source: not shared
  ASSERT_EQ(shared.size(), 2u) << described(shared);
  EXPECT_EQ(shared[0].describe(), "terrain seed 5: a (a-1) and b (b-1)");
  EXPECT_EQ(shared[1].describe(), "route seed 50: a (a-1) and c (c-1)");
  EXPECT_TRUE(shared_seeds({sources[0]}).empty());
  EXPECT_TRUE(shared_seeds({}).empty());
}

TEST(SharedSeeds, ATestTerrainPlantedInTheTrainingSuiteIsFound) {
  Suite train = load_suite("train");
  const Suite test = load_suite("hybrid-test");
  const Route& test_route = test.routes.at(10);
  train.routes.at(3).terrain.seed = test_route.terrain.seed;
  const std::vector<SharedSeed> shared = shared_seeds({suite_seed_source(test), suite_seed_source(train)});
  ASSERT_EQ(shared.size(), 2u) << described(shared);  // its terrain seed and the route seed drawn from it
  EXPECT_EQ(shared[0].kind, "terrain seed");
  EXPECT_EQ(shared[0].seed, test_route.terrain.seed);
  EXPECT_EQ(shared[0].first_route, test_route.id);
  EXPECT_EQ(shared[0].second_route, train.routes[3].id);
  EXPECT_EQ(shared[1].kind, "route seed");
  EXPECT_EQ(shared[1].seed, suite_route_seed(test_route.terrain.seed));
}

}  // namespace
}  // namespace offroad
