#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <set>

#include "core/json_reader.h"
#include "core/paths.h"
#include "offroad/error.h"
#include "scenario/route_generator.h"
#include "scenario/suite.h"
#include "terrain/generator.h"
#include "terrain/traversability.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

TEST(Suites, CommittedSuitesHaveThePapersSplitAndTheLargeTestSuites) {
  EXPECT_EQ(suite_names(), (std::vector<std::string>{"hybrid", "hybrid-test", "obstacles", "obstacles-test", "slopes",
                                                     "slopes-test", "train", "validation", "validation-large"}));
  // the paper view, and the held-out test suites that give the table's headline cells
  const std::map<std::string, std::pair<std::string, size_t>> sizes = {
      {"slopes", {"slopes", 8}},          {"obstacles", {"obstacles", 8}},          {"hybrid", {"hybrid", 15}},
      {"slopes-test", {"slopes", 100}}, {"obstacles-test", {"obstacles", 100}}, {"hybrid-test", {"hybrid", 100}}};
  for (const auto& [name, expected] : sizes) {
    const Suite s = load_suite(name);
    EXPECT_EQ(s.routes.size(), expected.second) << name;
    EXPECT_EQ(s.category, expected.first);
    for (const auto& r : s.routes) EXPECT_EQ(r.category, expected.first);
  }
  EXPECT_GE(load_suite("train").routes.size(), 50u);
  // validation: 20 routes of each category (validation-large: 50), in turn, each route keeping its own
  // category
  for (const auto& [name, size] : {std::pair<std::string, size_t>{"validation", 60}, {"validation-large", 150}}) {
    const Suite validation = load_suite(name);
    EXPECT_EQ(validation.category, "validation");
    ASSERT_EQ(validation.routes.size(), size);
    const std::vector<std::string> order = {"slopes", "obstacles", "hybrid"};
    for (size_t i = 0; i < validation.routes.size(); ++i) {
      EXPECT_EQ(validation.routes[i].category, order[i % 3]) << validation.routes[i].id;
      EXPECT_EQ(validation.routes[i].terrain.preset, order[i % 3]) << validation.routes[i].id;
    }
  }
}

TEST(Suites, EveryCommittedRouteIsFeasibleOnItsRegeneratedTerrain) {
  for (const auto& name : suite_names()) {
    for (const Route& r : load_suite(name).routes) {
      SCOPED_TRACE(r.id);
      const Terrain terrain = generate_terrain(r.terrain);
      const TraversabilityMap map(terrain, {});
      std::string why;
      EXPECT_TRUE(path_is_feasible(map, r.reference_path, &why)) << why;
      EXPECT_GE(r.length(), 150.0);
      EXPECT_LE(r.length(), 400.0);
      EXPECT_EQ(r.reference_path.front(), r.start.position());
      EXPECT_LE((r.reference_path.back() - r.goal).norm(), r.goal_radius);
      EXPECT_DOUBLE_EQ(r.goal_radius, 5.0);
      EXPECT_DOUBLE_EQ(r.time_limit_s, std::ceil(30.0 + r.length() / 3.0));
      const Vec2 first = r.reference_path[1] - r.reference_path[0];
      EXPECT_NEAR(wrap_angle(std::atan2(first.y, first.x) - r.start.yaw), 0.0, 1e-3);
      for (size_t i = 1; i < r.reference_path.size(); ++i)
        ASSERT_LE((r.reference_path[i] - r.reference_path[i - 1]).norm(), 2.02);
      EXPECT_GE(min_turn_radius(r.reference_path), 8.0);
      EXPECT_TRUE(map.passable(static_cast<int>(r.start.x + 128), static_cast<int>(r.start.y + 128)));
    }
  }
}

TEST(Suites, TestRoutesCannotBeDrivenStraightAtTheGoal) {
  std::vector<Route> obstacles = load_suite("obstacles").routes, slopes = load_suite("slopes").routes;
  for (const Route& r : load_suite("obstacles-test").routes) obstacles.push_back(r);
  for (const Route& r : load_suite("slopes-test").routes) slopes.push_back(r);
  for (const Route& r : obstacles) {
    const Terrain terrain = generate_terrain(r.terrain);
    const TraversabilityMap map(terrain, {});
    EXPECT_TRUE(segment_hits_obstacle(map, r.start.position(), r.goal, 1.0)) << r.id;
    double nearest = 1e9;
    for (const auto& p : r.reference_path) nearest = std::min(nearest, terrain.obstacle_distance(p.x, p.y));
    EXPECT_LT(nearest, 15.0) << r.id;
  }
  for (const Route& r : slopes) {
    const Terrain terrain = generate_terrain(r.terrain);
    EXPECT_GE(segment_steep_length(TraversabilityMap(terrain, {}), r.start.position(), r.goal), 6.0) << r.id;
  }
}

TEST(Suites, TrainingTerrainsAreHeldOutFromTestTerrains) {
  std::set<std::pair<std::string, uint64_t>> test;
  std::set<std::string> ids;
  for (const std::string name : {"slopes", "obstacles", "hybrid"})
    for (const Route& r : load_suite(name).routes) {
      test.insert({r.terrain.preset, r.terrain.seed});
      EXPECT_TRUE(ids.insert(r.id).second) << r.id;
    }
  std::set<std::string> presets;
  for (const Route& r : load_suite("train").routes) {
    EXPECT_EQ(test.count({r.terrain.preset, r.terrain.seed}), 0u) << r.id;
    presets.insert(r.terrain.preset);
  }
  EXPECT_EQ(presets.size(), 4u);
}

// The generator spec with the large suites cut to their first `keep` routes (their seed ranges only
// shrink, so the spec stays valid), written into `dir`.
fs::path spec_with_short_large_suites(const fs::path& dir, int keep) {
  nlohmann::json spec = nlohmann::json::parse(read_file(data_path("scenarios/generator.json")));
  for (auto& s : spec["suites"])
    if (s["count"].get<int>() > 50) s["count"] = keep;
  const fs::path file = dir / "generator.json";
  write_file_atomic(file, spec.dump(2));
  return file;
}

TEST(Suites, RegenerationReproducesTheCommittedFiles) {
  // every route of the paper view and the training suite, and the first routes of each large one
  // (the whole of them takes ~30 s; `offroad scenarios generate --in-place` rewrites them all)
  const fs::path out = fs::path(OFFROAD_TEST_TMP) / "regenerated_scenarios";
  fs::remove_all(out);
  fs::create_directories(out);
  const int keep = 3;
  const auto files = generate_suites(out, spec_with_short_large_suites(out, keep));
  ASSERT_EQ(files.size(), suite_names().size());
  for (const auto& file : files) {
    const std::string name = file.stem().string();
    Suite committed = load_suite(name);
    if (committed.routes.size() > 50) committed.routes.resize(keep);
    // the "generator" field names the spec it was made from, so the suites are compared as rendered
    EXPECT_EQ(suite_to_json(load_suite(file.string())), suite_to_json(committed)) << file;
  }
  Suite train = load_suite("train");
  train.routes.resize(6);
  EXPECT_EQ(suite_to_json(generate_suite("train", 6)), suite_to_json(train));
  for (const auto& name : suite_names())
    EXPECT_EQ(suite_to_json(load_suite(name)), read_file(data_path("scenarios/" + name + ".json"))) << name;
}

TEST(Suites, TheGeneratorRefusesSuitesWhoseSeedRangesOverlap) {
  const fs::path dir = fs::path(OFFROAD_TEST_TMP) / "overlapping_spec";
  fs::remove_all(dir);
  fs::create_directories(dir);
  nlohmann::json spec = nlohmann::json::parse(read_file(data_path("scenarios/generator.json")));
  // hybrid-test may use 30000-31999 (100 routes x 20 terrains); a new suite at 31990 would meet it
  spec["suites"].push_back({{"name", "extra"}, {"category", "hybrid"}, {"count", 1}, {"first_seed", 31990},
                            {"terrains", {{{"preset", "hybrid"}, {"challenge", "any"}}}}});
  write_file_atomic(dir / "generator.json", spec.dump(2));
  const std::string error = error_of([&] { generate_suites(dir, dir / "generator.json"); });
  EXPECT_NE(error.find("terrain seeds 31990-32009 overlap those of suite \"hybrid-test\" (30000-31999"),
            std::string::npos)
      << error;
  EXPECT_NE(error.find("suites[" + std::to_string(spec["suites"].size() - 1) + "]"), std::string::npos) << error;
  EXPECT_FALSE(fs::exists(dir / "hybrid.json"));  // refused before anything was written
}

class MalformedSuite : public ::testing::Test {
 protected:
  void SetUp() override {
    original_ = nlohmann::json::parse(read_file(data_path("scenarios/slopes.json")));
    dir_ = fs::path(OFFROAD_TEST_TMP) / "scenario";
    fs::create_directories(dir_);
  }
  // Writes a variant of the slopes suite and returns the error loading it gives.
  std::string load_modified(const std::function<void(nlohmann::json&)>& change) {
    nlohmann::json j = original_;
    change(j);
    const fs::path file = dir_ / "bad.json";
    write_file_atomic(file, j.dump(1));
    return error_of([&] { load_suite(file.string()); });
  }
  nlohmann::json original_;
  fs::path dir_;
};

TEST_F(MalformedSuite, ErrorsNameTheFileAndTheField) {
  const auto has = [](const std::string& message, const std::string& part) {
    return message.find(part) != std::string::npos && message.find("bad.json") != std::string::npos;
  };
  EXPECT_PRED2(has, load_modified([](auto& j) { j["routes"][2].erase("goal"); }), "routes[2]: missing field \"goal\"");
  EXPECT_PRED2(has, load_modified([](auto& j) { j["routes"][2]["goal"]["x"] = "abc"; }), "routes[2].goal.x: expected a number");
  EXPECT_PRED2(has, load_modified([](auto& j) { j["routes"][1]["goal"]["y"] = 500.0; }), "routes[1].goal.y: value 500 out of range");
  EXPECT_PRED2(has, load_modified([](auto& j) { j["routes"][0]["start"]["yaw"] = 7.0; }), "routes[0].start.yaw: value 7 out of range");
  EXPECT_PRED2(has, load_modified([](auto& j) { j["routes"][0]["terrain"]["preset"] = "moon"; }),
               "routes[0].terrain.preset: unknown terrain preset \"moon\"");
  EXPECT_PRED2(has, load_modified([](auto& j) { j["routes"][0]["terrain"]["params"] = {{"hill_count", -2}}; }),
               "routes[0].terrain.params.hill_count: value -2 out of range");
  EXPECT_PRED2(has, load_modified([](auto& j) { j["routes"][0]["terrain"]["seed"] = -1; }),
               "routes[0].terrain.seed: expected a non-negative integer");
  EXPECT_PRED2(has, load_modified([](auto& j) { j["routes"][3]["id"] = j["routes"][0]["id"]; }), "routes[3].id: duplicate route id");
  EXPECT_PRED2(has, load_modified([](auto& j) { j["routes"][0]["length_m"] = 10.0; }), "routes[0].length_m: states");
  EXPECT_PRED2(has, load_modified([](auto& j) { j["routes"][0]["reference_path"] = {{0, 0}}; }),
               "routes[0].reference_path: needs at least 2 points");
  EXPECT_PRED2(has, load_modified([](auto& j) { j["routes"][0]["reference_path"][3] = {1.0, "x"}; }),
               "routes[0].reference_path[3][1]: expected a number");
  EXPECT_PRED2(has, load_modified([](auto& j) { j["routes"][0]["goal_radius"] = 0.0; }), "routes[0].goal_radius: value 0 out of range");
  EXPECT_PRED2(has, load_modified([](auto& j) { j["routes"][0]["speed"] = 3; }), "routes[0]: unknown field \"speed\"");
  EXPECT_PRED2(has, load_modified([](auto& j) { j["category"] = "moon"; }), "category: unknown category");
  EXPECT_PRED2(has, load_modified([](auto& j) { j["routes"][0]["reference_path"][0] = {50.0, 50.0}; }),
               "routes[0].reference_path[0]: the path must begin at start");
  // syntax errors name the file too
  const fs::path broken = dir_ / "broken.json";
  write_file_atomic(broken, "{\"name\": \"x\", \"routes\": [");
  const std::string syntax = error_of([&] { load_suite(broken.string()); });
  EXPECT_NE(syntax.find("broken.json: invalid JSON"), std::string::npos) << syntax;
  EXPECT_NE(error_of([] { load_suite("no_such_suite"); }).find("suite \"no_such_suite\": no such suite"), std::string::npos);
}

// A route that starts on its goal, or is a few metres long, would count as an instant success.
TEST_F(MalformedSuite, RefusesDegenerateRoutes) {
  const std::string on_goal = load_modified([](auto& j) {
    auto& r = j["routes"][0];
    r["goal"] = {{"x", r["start"]["x"]}, {"y", r["start"]["y"]}};
    r["reference_path"] = {{r["start"]["x"], r["start"]["y"]}, {r["start"]["x"], r["start"]["y"]}};
    r["length_m"] = 0.0;
  });
  EXPECT_NE(on_goal.find("bad.json: routes[0].goal: the start is 0.00 m from the goal, within goal_radius"),
            std::string::npos) << on_goal;
  const std::string short_path = load_modified([](auto& j) {
    auto& r = j["routes"][1];
    const double x = r["start"]["x"], y = r["start"]["y"];
    r["goal"] = {{"x", x + 8.0}, {"y", y}};
    r["goal_radius"] = 0.5;
    r["reference_path"] = {{x, y}, {x + 8.0, y}};
    r["length_m"] = 8.0;
  });
  EXPECT_NE(short_path.find("bad.json: routes[1].reference_path: is 8.00 m long; a route needs at least 10 m"),
            std::string::npos) << short_path;
}

TEST_F(MalformedSuite, RefusesDuplicateKeys) {
  std::string text = read_file(data_path("scenarios/slopes.json"));
  const size_t radius = text.find("\"goal_radius\"", text.find("\"id\": \"slopes-02\""));
  ASSERT_NE(radius, std::string::npos);
  text.insert(radius, "\"goal_radius\": 50, ");
  const fs::path file = dir_ / "duplicate.json";
  write_file_atomic(file, text);
  const std::string error = error_of([&] { load_suite(file.string()); });
  EXPECT_NE(error.find("duplicate.json: routes[1]: duplicate key \"goal_radius\""), std::string::npos) << error;
}

// Load refuses a start within the goal radius, so the generator must never draw one, even when
// the goal radius is large next to the route lengths.
TEST(RouteGenerator, NeverStartsWithinTheGoalRadius) {
  const Terrain terrain = generate_terrain({"flat", 3, nlohmann::json::object()});
  RouteOptions options;
  options.min_length_m = 10;
  options.max_length_m = 60;
  options.goal_radius_m = 20;
  const RoutePlanner planner(terrain, options);
  int routes = 0;
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    Rng rng(seed);
    const auto route = random_route(planner, rng);
    if (!route) continue;
    ++routes;
    EXPECT_GT((route->goal - route->start.position()).norm(), options.goal_radius_m) << "seed " << seed;
    EXPECT_GE(route->length(), kMinRouteLength);
  }
  EXPECT_GT(routes, 0);
}

// `offroad scenarios generate --category` builds its suite from the bundled suite's spec: the same
// category and seeds give the bundled routes (ids aside), and other seeds give new terrains.
TEST(Suites, CustomSuiteFollowsTheBundledSpecOfItsCategory) {
  const Suite same = generate_custom_suite({"again", "obstacles", 2, 2000});
  const Suite bundled = load_suite("obstacles");
  ASSERT_EQ(same.routes.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(same.routes[i].terrain.seed, bundled.routes[i].terrain.seed);
    EXPECT_EQ(same.routes[i].reference_path, bundled.routes[i].reference_path);
  }
  EXPECT_EQ(same.routes[1].id, "again-02");
  EXPECT_EQ(same.category, "obstacles");
  const Suite other = generate_custom_suite({"new", "obstacles", 1, 7000});
  EXPECT_GE(other.routes[0].terrain.seed, 7000u);
  EXPECT_NE(error_of([] { generate_custom_suite({"x", "moon", 1, 0}); }).find("category \"moon\""), std::string::npos);
  EXPECT_NE(error_of([] { generate_custom_suite({"a/b", "hybrid", 1, 0}); }).find("suite name \"a/b\""), std::string::npos);
  EXPECT_NE(error_of([] { generate_custom_suite({"x", "hybrid", 2, std::numeric_limits<uint64_t>::max()}); })
                .find("would pass 2^64 - 1"),
            std::string::npos);
}

TEST(RouteGenerator, RandomRoutesAreSeededAndMeetTheirOptions) {
  const Terrain terrain = generate_terrain({"hybrid", 77, nlohmann::json::object()});
  RouteOptions options;
  options.challenge = RouteChallenge::any;
  const RoutePlanner planner(terrain, options);
  Rng a(5), b(5);
  const auto r1 = random_route(planner, a), r2 = random_route(planner, b);
  ASSERT_TRUE(r1 && r2);
  EXPECT_EQ(r1->reference_path, r2->reference_path);
  EXPECT_EQ(r1->terrain.seed, 77u);
  EXPECT_TRUE(path_is_feasible(planner.map(), r1->reference_path));
  EXPECT_TRUE(meets_challenge(planner.map(), r1->start.position(), r1->goal, options));
  EXPECT_GE(r1->length(), options.min_length_m);
  EXPECT_LE(r1->length(), options.max_length_m);
  Rng c(6);
  const auto r3 = random_route(planner, c);
  ASSERT_TRUE(r3);
  EXPECT_NE(r3->reference_path, r1->reference_path);

  RouteOptions impossible = options;
  impossible.min_length_m = impossible.max_length_m = 2000;
  impossible.max_attempts = 5;
  Rng d(1);
  EXPECT_FALSE(random_route(terrain, impossible, d));
}

TEST(RouteGenerator, PlannerDetoursAroundABlockingWall) {
  // a wall across the middle of a flat map: the straight line is blocked, the plan goes round it
  Terrain terrain = generate_terrain({"flat", 1, nlohmann::json::object()});
  Obstacle wall;
  wall.shape = Obstacle::Shape::box;
  wall.kind = "wall";
  wall.yaw = M_PI / 2;
  wall.size[0] = 40, wall.size[1] = 0.2, wall.size[2] = 1;
  terrain.obstacles.push_back(wall);
  const RoutePlanner planner(terrain, RouteOptions{});
  EXPECT_TRUE(segment_hits_obstacle(planner.map(), {-80, 0}, {80, 0}, 1.0));
  const auto path = planner.plan({-80, 0}, {80, 0});
  ASSERT_TRUE(path);
  double widest = 0;
  for (const auto& p : *path) widest = std::max(widest, std::abs(p.y));
  EXPECT_GT(widest, 40.0 + 2.0);
  EXPECT_TRUE(path_is_feasible(planner.map(), *path));
  EXPECT_GE(min_turn_radius(*path), 8.0);
}

}  // namespace
}  // namespace offroad
