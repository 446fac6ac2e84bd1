#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include "offroad/error.h"
#include "terrain/generator.h"
#include "terrain/preset.h"
#include "terrain/traversability.h"

namespace offroad {
namespace {

Terrain make(const std::string& preset, uint64_t seed, nlohmann::json params = nlohmann::json::object()) {
  return generate_terrain({preset, seed, std::move(params)});
}

double steep_share(const Terrain& t, double degrees) {
  const TraversabilityMap m(t, {});
  int steep = 0;
  for (int iy = 0; iy < m.ny(); ++iy)
    for (int ix = 0; ix < m.nx(); ++ix) steep += m.gradient(ix, iy).norm() > std::tan(degrees * M_PI / 180);
  return static_cast<double>(steep) / (m.nx() * m.ny());
}

std::map<std::string, int> kinds(const Terrain& t) {
  std::map<std::string, int> count;
  for (const auto& o : t.obstacles) ++count[o.kind];
  return count;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

TEST(Terrain, PresetsAreListed) {
  EXPECT_EQ(terrain_preset_names(), (std::vector<std::string>{"flat", "hybrid", "obstacles", "slopes"}));
}

TEST(Terrain, SameSpecGivesIdenticalTerrainAndSeedsDiffer) {
  for (const std::string preset : {"slopes", "obstacles", "hybrid"}) {
    const Terrain a = make(preset, 7), b = make(preset, 7), c = make(preset, 8);
    ASSERT_EQ(a.heightmap.z.size(), b.heightmap.z.size());
    EXPECT_EQ(0, std::memcmp(a.heightmap.z.data(), b.heightmap.z.data(), a.heightmap.z.size() * sizeof(float))) << preset;
    ASSERT_EQ(a.obstacles.size(), b.obstacles.size());
    for (size_t i = 0; i < a.obstacles.size(); ++i) {
      EXPECT_EQ(a.obstacles[i].x, b.obstacles[i].x);
      EXPECT_EQ(a.obstacles[i].z, b.obstacles[i].z);
      EXPECT_EQ(a.obstacles[i].kind, b.obstacles[i].kind);
    }
    EXPECT_NE(a.heightmap.z, c.heightmap.z) << preset;
  }
}

TEST(Terrain, MapIs256MetresAtOneMetreCentredOnOrigin) {
  const Terrain t = make("hybrid", 1);
  EXPECT_EQ(t.heightmap.nx, 257);
  EXPECT_EQ(t.heightmap.ny, 257);
  EXPECT_DOUBLE_EQ(t.heightmap.x0, -128.0);
  EXPECT_DOUBLE_EQ(t.heightmap.x_max(), 128.0);
  EXPECT_EQ(t.preset, "hybrid");
  EXPECT_EQ(t.seed, 1u);
}

TEST(Terrain, FlatIsFlatAndEmpty) {
  const Terrain t = make("flat", 3);
  for (float z : t.heightmap.z) ASSERT_EQ(z, 0.0f);
  EXPECT_TRUE(t.obstacles.empty());
}

TEST(Terrain, SlopesHaveSteepAreasAndRelief) {
  for (uint64_t seed : {1, 2, 3}) {
    const Terrain t = make("slopes", seed);
    EXPECT_GT(steep_share(t, 20.0), 0.10) << seed;
    EXPECT_GT(steep_share(t, 25.0), 0.05) << seed;
    EXPECT_GT(t.heightmap.max_height() - t.heightmap.min_height(), 10.0f) << seed;
    EXPECT_LE(t.obstacles.size(), 10u);
  }
}

TEST(Terrain, ObstaclesHaveEveryKindAndDitchesAndSitOnTheGround) {
  const Terrain t = make("obstacles", 4);
  const auto count = kinds(t);
  EXPECT_GE(count.at("boulder"), 60);
  EXPECT_GE(count.at("log"), 15);
  EXPECT_GE(count.at("fence"), 5);
  EXPECT_GE(count.at("wall"), 4);
  EXPECT_GT(TraversabilityMap(t, {}).ditch_cell_count(), 200);
  EXPECT_LT(steep_share(t, 20.0), 0.05);  // gentle ground apart from the ditch walls
  const Heightmap& h = t.heightmap;
  for (const auto& o : t.obstacles) {
    const double ground = h.height(o.x, o.y);
    const double bottom = o.shape == Obstacle::Shape::box ? o.z - o.size[2] : o.z - o.size[0];
    EXPECT_LE(bottom, ground + 1e-6) << o.kind << " floats at (" << o.x << ", " << o.y << ")";
    EXPECT_GT(o.top(), ground + 0.1) << o.kind << " is buried at (" << o.x << ", " << o.y << ")";
  }
}

TEST(Terrain, DitchesAreDeepAndNarrow) {
  const Terrain t = make("obstacles", 4);
  const TraversabilityMap m(t, {});
  // the deepest ditch sample lies 1-2.5 m below its surroundings 5 m away
  double deepest = 0;
  for (int iy = 5; iy < m.ny() - 5; ++iy)
    for (int ix = 5; ix < m.nx() - 5; ++ix) {
      if (!m.is_ditch(ix, iy)) continue;
      const Heightmap& h = t.heightmap;
      const double around = 0.25 * (h.at(ix - 5, iy) + h.at(ix + 5, iy) + h.at(ix, iy - 5) + h.at(ix, iy + 5));
      deepest = std::max(deepest, around - h.at(ix, iy));
    }
  EXPECT_GT(deepest, 0.9);
  EXPECT_LT(deepest, 2.6);
}

TEST(Terrain, HybridMixesSlopesObstaclesAndEasyGround) {
  for (uint64_t seed : {1, 2}) {
    const Terrain t = make("hybrid", seed);
    EXPECT_GT(steep_share(t, 20.0), 0.03) << seed;
    EXPECT_LT(steep_share(t, 20.0), 0.40) << seed;
    EXPECT_GE(t.obstacles.size(), 30u) << seed;
    EXPECT_GT(TraversabilityMap(t, {}).ditch_cell_count(), 50) << seed;
  }
}

TEST(Terrain, ParamsOverridePresetFields) {
  const Terrain none = make("obstacles", 4, {{"boulder_count", 0}, {"ditch_count", 0}});
  EXPECT_EQ(kinds(none).count("boulder"), 0u);
  EXPECT_EQ(TraversabilityMap(none, {}).ditch_cell_count(), 0);
  EXPECT_GT(kinds(none).at("log"), 0);
  const Terrain small = make("slopes", 4, {{"size_m", 128}, {"cell_m", 0.5}});
  EXPECT_EQ(small.heightmap.nx, 257);
  EXPECT_DOUBLE_EQ(small.heightmap.x0, -64.0);
  const Terrain tall = make("flat", 1, {{"noise_amplitude_m", 3.0}});
  EXPECT_GT(tall.heightmap.max_height() - tall.heightmap.min_height(), 1.0f);
}

TEST(Terrain, BadParamsAreRejectedByName) {
  EXPECT_NE(error_of([] { make("obstacles", 1, {{"boulder_count", -1}}); }).find("params.boulder_count: value -1 out of range"),
            std::string::npos);
  EXPECT_NE(error_of([] { make("obstacles", 1, {{"boulders", 3}}); }).find("unknown field \"boulders\""), std::string::npos);
  EXPECT_NE(error_of([] { make("slopes", 1, {{"hill_height_m", 5}}); }).find("params.hill_height_m: expected [min, max]"),
            std::string::npos);
  EXPECT_NE(error_of([] { make("slopes", 1, {{"hill_height_m", {9, 5}}}); }).find("min is greater than max"), std::string::npos);
  EXPECT_NE(error_of([] { make("slopes", 1, {{"cell_m", 0.3}}); }).find("whole multiple"), std::string::npos);
  EXPECT_NE(error_of([] { make("slopes", 1, {{"description", "x"}}); }).find("unknown field \"description\""), std::string::npos);
  EXPECT_NE(error_of([] { make("nowhere", 1); }).find("terrain preset \"nowhere\": no such preset"), std::string::npos);
  EXPECT_NE(error_of([] { make("../flat", 1); }).find("not a preset name"), std::string::npos);
}

TEST(Traversability, ObstaclesDitchesAndSlopesBlockPaths) {
  const Terrain flat = make("flat", 1);
  std::string why;
  EXPECT_TRUE(path_is_feasible(flat, {{-50, 0}, {50, 0}}, {}, &why)) << why;
  EXPECT_FALSE(path_is_feasible(flat, {{-50, 0}, {125, 0}}, {}, &why));
  EXPECT_NE(why.find("map edge"), std::string::npos) << why;
  EXPECT_FALSE(path_is_feasible(flat, {{0, 0}}, {}, &why));

  const Terrain obstacles = make("obstacles", 4);
  const Obstacle& boulder = *std::find_if(obstacles.obstacles.begin(), obstacles.obstacles.end(),
                                          [](const Obstacle& o) { return o.kind == "boulder"; });
  EXPECT_FALSE(path_is_feasible(obstacles, {{boulder.x - 3, boulder.y + 0.5}, {boulder.x + 3, boulder.y + 0.5}}, {}, &why));
  EXPECT_NE(why.find("obstacle clearance"), std::string::npos) << why;

  // a path across the deepest ditch sample fails on the ditch (or its walls), whatever its direction
  const TraversabilityMap m(obstacles, {});
  int dx = -1, dy = -1;
  for (int iy = 20; iy < m.ny() - 20 && dx < 0; ++iy)
    for (int ix = 20; ix < m.nx() - 20 && dx < 0; ++ix)
      if (m.is_ditch(ix, iy) && obstacles.obstacle_distance(m.position(ix, iy).x, m.position(ix, iy).y) > 8) dx = ix, dy = iy;
  ASSERT_GE(dx, 0);
  const Vec2 c = m.position(dx, dy);
  for (const Vec2 d : {Vec2{1, 0}, Vec2{0, 1}, Vec2{0.6, 0.8}}) EXPECT_FALSE(path_is_feasible(m, {c - 6 * d, c + 6 * d}, &why));

  // straight up the steepest sample of a slopes map exceeds the grade limit
  const Terrain slopes = make("slopes", 2);
  const TraversabilityMap s(slopes, {});
  int bx = 0, by = 0;
  for (int iy = 20; iy < s.ny() - 20; ++iy)
    for (int ix = 20; ix < s.nx() - 20; ++ix)
      if (s.gradient(ix, iy).norm() > s.gradient(bx, by).norm()) bx = ix, by = iy;
  const Vec2 g = s.gradient(bx, by), up = (1.0 / g.norm()) * g, p = s.position(bx, by);
  EXPECT_FALSE(path_is_feasible(s, {p - 2 * up, p + 2 * up}, &why));
  EXPECT_NE(why.find("exceed the limits"), std::string::npos) << why;
}

TEST(TerrainPng, WritesAPngOfTheRequestedScale) {
  const std::filesystem::path file = std::filesystem::path(OFFROAD_TEST_TMP) / "terrain" / "obstacles.png";
  std::filesystem::remove(file);
  Route route;
  route.id = "demo";
  route.start = {-60, -60, 0.5};
  route.goal = {60, 40};
  route.reference_path = {{-60, -60}, {0, -20}, {60, 40}};
  write_terrain_png(make("obstacles", 4), &route, file, 2.0);
  std::ifstream in(file, std::ios::binary);
  unsigned char header[24] = {};
  in.read(reinterpret_cast<char*>(header), sizeof header);
  ASSERT_TRUE(in);
  EXPECT_EQ(std::string(reinterpret_cast<char*>(header) + 1, 3), "PNG");
  const auto be32 = [&](int k) { return (header[k] << 24) | (header[k + 1] << 16) | (header[k + 2] << 8) | header[k + 3]; };
  EXPECT_EQ(be32(16), 512);  // IHDR width: 256 m at 2 px/m
  EXPECT_EQ(be32(20), 512);
  EXPECT_THROW(write_terrain_png(make("flat", 1), nullptr, file, 0.0), InputError);
}

}  // namespace
}  // namespace offroad
