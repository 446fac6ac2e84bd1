#include "scenario/suite.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>

#include "core/json_reader.h"
#include "core/paths.h"
#include "core/random.h"
#include "offroad/error.h"
#include "scenario/route_generator.h"
#include "terrain/generator.h"
#include "terrain/preset.h"

namespace offroad {

namespace fs = std::filesystem;

namespace {

// "validation": a suite of routes of several categories (each route keeps its own), for choosing
// checkpoints and never for the table
const std::vector<std::string> kCategories = {"slopes", "obstacles", "hybrid", "train", "validation"};

std::string join(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

std::string category(const JsonField& f) {
  const std::string c = f.string();
  if (std::find(kCategories.begin(), kCategories.end(), c) == kCategories.end())
    f.fail("unknown category \"" + c + "\" (known: " + join(kCategories) + ")");
  return c;
}

Vec2 point(const JsonField& f, double half) {
  if (!f.is_array() || f.size() != 2) f.fail("expected a point [x, y]");
  return {f.at(0).number(-half, half), f.at(1).number(-half, half)};
}

std::string number(double v, int decimals);

Route parse_route(const JsonField& r, const std::vector<std::string>& presets) {
  r.expect_only({"id", "category", "terrain", "start", "goal", "goal_radius", "time_limit_s", "length_m", "reference_path"});
  Route route;
  route.id = r["id"].string();
  if (route.id.empty()) r["id"].fail("must not be empty");
  route.category = category(r["category"]);

  const JsonField t = r["terrain"];
  t.expect_only({"preset", "seed", "params"});
  route.terrain.preset = t["preset"].string();
  if (std::find(presets.begin(), presets.end(), route.terrain.preset) == presets.end())
    t["preset"].fail("unknown terrain preset \"" + route.terrain.preset + "\" (known: " + join(presets) + ")");
  route.terrain.seed = t["seed"].unsigned_integer();
  double half = 0;
  if (auto params = t.find("params")) {
    if (!params->is_object()) params->fail("expected an object of preset overrides");
    route.terrain.params = params->raw();
    half = 0.5 * load_terrain_preset(route.terrain.preset, &*params).size_m;
  } else {
    half = 0.5 * load_terrain_preset(route.terrain.preset).size_m;
  }

  const JsonField s = r["start"];
  s.expect_only({"x", "y", "yaw"});
  route.start = {s["x"].number(-half, half), s["y"].number(-half, half), s["yaw"].number(-3.1416, 3.1416)};
  const JsonField g = r["goal"];
  g.expect_only({"x", "y"});
  route.goal = {g["x"].number(-half, half), g["y"].number(-half, half)};
  route.goal_radius = r["goal_radius"].number(0.5, 100.0);
  route.time_limit_s = r["time_limit_s"].number(1.0, kMaxRouteTimeLimit);

  const JsonField path = r["reference_path"];
  const size_t n = path.size();
  if (n < 2) path.fail("needs at least 2 points, got " + std::to_string(n));
  for (size_t i = 0; i < n; ++i) route.reference_path.push_back(point(path.at(i), half));
  if ((route.reference_path.front() - route.start.position()).norm() > 0.5)
    path.at(0).fail("the path must begin at start");
  if ((route.reference_path.back() - route.goal).norm() > route.goal_radius)
    path.at(n - 1).fail("the path must end within goal_radius of goal");
  // an episode succeeds once the vehicle is within goal_radius, so such a route would count as an
  // instant success and measure nothing
  const double start_to_goal = (route.goal - route.start.position()).norm();
  if (start_to_goal <= route.goal_radius)
    g.fail("the start is " + number(start_to_goal, 2) + " m from the goal, within goal_radius " +
           number(route.goal_radius, 2) + " m");
  if (route.length() < kMinRouteLength)
    path.fail("is " + number(route.length(), 2) + " m long; a route needs at least " + number(kMinRouteLength, 0) + " m");

  const JsonField length = r["length_m"];
  const double stated = length.number(0.0, 1e5), actual = route.length();
  if (std::abs(stated - actual) > 0.01 * actual)
    length.fail("states " + std::to_string(stated) + " m but the reference path is " + std::to_string(actual) + " m long");
  return route;
}

std::string number(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v + 0.0);  // + 0.0 turns -0 into 0
  std::string s = buf;
  if (s.find_first_not_of("-0.") == std::string::npos) s = s.substr(s[0] == '-' ? 1 : 0);
  return s;
}

std::string quoted(const std::string& s) { return nlohmann::json(s).dump(); }

// --- generation ---

struct TerrainChoice {
  std::string preset;
  RouteChallenge challenge = RouteChallenge::none;
  std::string category;  // of the routes drawn on it: the entry's "category", else the suite's
};

struct SuiteSpec {
  std::string name, category;
  int count = 0;
  uint64_t first_seed = 0;
  int max_terrains_per_route = 20;
  std::vector<TerrainChoice> terrains;  // cycled over the routes
  std::string where;  // "<file>: suites[i]", for errors
};

RouteChallenge challenge(const JsonField& f) {
  const std::string c = f.string();
  if (c == "none") return RouteChallenge::none;
  if (c == "obstacles") return RouteChallenge::obstacles;
  if (c == "slopes") return RouteChallenge::slopes;
  if (c == "any") return RouteChallenge::any;
  f.fail("unknown challenge \"" + c + "\" (known: none, obstacles, slopes, any)");
}

// A suite is found as scenarios/<name>.json, next to generator.json
bool usable_suite_name(const std::string& name) {
  return !name.empty() && name != "generator" && name.find_first_of("/\\.") == std::string::npos;
}

// The terrain seeds a suite may use: [first_seed, first_seed + count x max_terrains_per_route),
// counted up without wrapping past 2^64 - 1 back to terrains already used.
uint64_t seed_span(const SuiteSpec& spec) {
  const uint64_t seeds = static_cast<uint64_t>(spec.count) * static_cast<uint64_t>(spec.max_terrains_per_route);
  if (spec.first_seed > std::numeric_limits<uint64_t>::max() - (seeds - 1))
    throw InputError(spec.where + ": first seed " + std::to_string(spec.first_seed) + " + " + std::to_string(seeds) +
                     " terrain seeds (count x max_terrains_per_route) would pass 2^64 - 1");
  return seeds;
}

// No two suites of a spec may draw from overlapping seed ranges: a test route on a training
// terrain (or one test suite repeating another's) would measure nothing held out.
void check_seed_ranges(const std::vector<SuiteSpec>& suites) {
  for (size_t a = 0; a < suites.size(); ++a)
    for (size_t b = a + 1; b < suites.size(); ++b) {
      const uint64_t a_last = suites[a].first_seed + (seed_span(suites[a]) - 1);
      const uint64_t b_last = suites[b].first_seed + (seed_span(suites[b]) - 1);
      if (suites[a].first_seed <= b_last && suites[b].first_seed <= a_last)
        throw InputError(suites[b].where + ": terrain seeds " + std::to_string(suites[b].first_seed) + "-" +
                         std::to_string(b_last) + " overlap those of suite \"" + suites[a].name + "\" (" +
                         std::to_string(suites[a].first_seed) + "-" + std::to_string(a_last) +
                         ", count x max_terrains_per_route); move its first_seed");
    }
}

struct GeneratorSpec {
  JsonDocument doc;
  RouteOptions options;
  std::vector<SuiteSpec> suites;
};

GeneratorSpec load_generator(const fs::path& file = {}) {
  GeneratorSpec g{JsonDocument::load(file.empty() ? data_path("scenarios/generator.json") : file), {}, {}};
  const JsonField root = g.doc.root();
  root.expect_only({"description", "routes", "suites"});
  const JsonField r = root["routes"];
  r.expect_only({"length_m", "goal_radius_m", "time_base_s", "time_speed_mps", "path_spacing_m", "map_margin_m",
                 "min_turn_radius_m", "smooth_turn_radius_m", "obstacle_block_distance_m", "min_steep_length_m",
                 "attempts_per_terrain"});
  RouteOptions& o = g.options;
  const JsonField len = r["length_m"];
  if (!len.is_array() || len.size() != 2) len.fail("expected [min, max]");
  o.min_length_m = len.at(0).number(kMinRouteLength, 5000.0);
  o.max_length_m = len.at(1).number(o.min_length_m, 5000.0);
  o.goal_radius_m = r["goal_radius_m"].number(0.5, 100.0);
  o.time_base_s = r["time_base_s"].number(0.0, 3600.0);
  o.time_speed_mps = r["time_speed_mps"].number(0.1, 50.0);
  o.path_spacing_m = r["path_spacing_m"].number(0.25, 20.0);
  o.map_margin_m = r["map_margin_m"].number(0.0, 500.0);
  o.min_turn_radius_m = r["min_turn_radius_m"].number(0.0, 1000.0);
  o.smooth_turn_radius_m = r["smooth_turn_radius_m"].number(o.min_turn_radius_m, 1000.0);
  o.obstacle_block_distance_m = r["obstacle_block_distance_m"].number(0.0, 50.0);
  o.min_steep_length_m = r["min_steep_length_m"].number(0.0, 1000.0);
  o.max_attempts = static_cast<int>(r["attempts_per_terrain"].integer(1, 100000));

  const std::vector<std::string> presets = terrain_preset_names();
  const JsonField suites = root["suites"];
  std::set<std::string> names;
  for (size_t i = 0; i < suites.size(); ++i) {
    const JsonField s = suites.at(i);
    s.expect_only({"name", "category", "count", "first_seed", "max_terrains_per_route", "terrains"});
    SuiteSpec spec{s["name"].string(), category(s["category"]), static_cast<int>(s["count"].integer(1, kMaxSuiteRoutes)),
                   s["first_seed"].unsigned_integer(), static_cast<int>(s.integer_or("max_terrains_per_route", 20, 1, 100000)),
                   {}, s.file() + ": " + s.path()};
    if (!usable_suite_name(spec.name)) s["name"].fail("not a usable suite name");
    if (!names.insert(spec.name).second) s["name"].fail("duplicate suite name \"" + spec.name + "\"");
    const JsonField t = s["terrains"];
    if (t.size() == 0) t.fail("needs at least one terrain");
    for (size_t k = 0; k < t.size(); ++k) {
      const JsonField c = t.at(k);
      c.expect_only({"preset", "challenge", "category"});
      TerrainChoice choice{c["preset"].string(), challenge(c["challenge"]),
                           c.find("category") ? category(c["category"]) : spec.category};
      if (std::find(presets.begin(), presets.end(), choice.preset) == presets.end())
        c["preset"].fail("unknown terrain preset \"" + choice.preset + "\" (known: " + join(presets) + ")");
      spec.terrains.push_back(choice);
    }
    g.suites.push_back(spec);
  }
  check_seed_ranges(g.suites);
  return g;
}

Suite build_suite(const SuiteSpec& spec, const RouteOptions& base, int max_routes) {
  Suite suite{spec.name, spec.category, {}};
  const int count = max_routes >= 0 ? std::min(max_routes, spec.count) : spec.count;
  seed_span(spec);
  // one fresh terrain per route; a terrain that yields no acceptable route is skipped, and the
  // next seed tried, so the result depends only on the spec
  uint64_t seed = spec.first_seed;
  for (int i = 0; i < count; ++i) {
    const TerrainChoice& choice = spec.terrains[i % spec.terrains.size()];
    RouteOptions options = base;
    options.challenge = choice.challenge;
    std::optional<Route> route;
    for (int tries = 0; tries < spec.max_terrains_per_route && !route; ++tries, ++seed) {
      const Terrain terrain = generate_terrain({choice.preset, seed, nlohmann::json::object()});
      Rng rng(suite_route_seed(seed));
      route = random_route(RoutePlanner(terrain, options), rng);
    }
    if (!route)
      throw InputError(spec.where + ": no feasible route " + std::to_string(i) + " on " +
                       std::to_string(spec.max_terrains_per_route) + " consecutive \"" + choice.preset +
                       "\" terrains; relax the route options");
    // <name>-01, <name>-02, ... (at least two digits) however long the name
    route->id = spec.name + (i + 1 < 10 ? "-0" : "-") + std::to_string(i + 1);
    route->category = choice.category;
    suite.routes.push_back(std::move(*route));
  }
  return suite;
}

// The checks shared by load_suite and parse_suite.
Suite suite_from_document(const JsonDocument& doc) {
  const JsonField root = doc.root();
  root.expect_only({"name", "category", "generator", "routes"});
  Suite suite;
  suite.name = root["name"].string();
  suite.category = category(root["category"]);
  const std::vector<std::string> presets = terrain_preset_names();
  const JsonField routes = root["routes"];
  std::set<std::string> ids;
  for (size_t i = 0; i < routes.size(); ++i) {
    Route r = parse_route(routes.at(i), presets);
    if (!ids.insert(r.id).second) routes.at(i)["id"].fail("duplicate route id \"" + r.id + "\"");
    suite.routes.push_back(std::move(r));
  }
  if (suite.routes.empty()) routes.fail("a suite needs at least one route");
  return suite;
}

}  // namespace

uint64_t suite_route_seed(uint64_t terrain_seed) { return derive_seed(terrain_seed, {hash_name("route")}); }

std::vector<std::string> suite_names() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(data_path("scenarios"), ec))
    if (entry.path().extension() == ".json" && entry.path().stem() != "generator")
      names.push_back(entry.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

Suite load_suite(const std::string& name_or_path) {
  const bool is_path = name_or_path.find('/') != std::string::npos || name_or_path.ends_with(".json");
  if (!is_path && name_or_path.empty()) throw InputError("load_suite: empty suite name");
  const fs::path file = is_path ? fs::path(name_or_path) : data_path("scenarios/" + name_or_path + ".json");
  if (!is_path && !fs::exists(file))
    throw InputError("suite \"" + name_or_path + "\": no such suite (" + file.string() + "; known: " + join(suite_names()) + ")");
  return suite_from_document(JsonDocument::load(file));
}

Suite parse_suite(const std::string& text, const std::string& name) {
  return suite_from_document(JsonDocument::parse(text, name));
}

std::string suite_to_json(const Suite& suite, const std::string& generator) {
  std::string out = "{\n";
  out += "  \"name\": " + quoted(suite.name) + ",\n";
  out += "  \"category\": " + quoted(suite.category) + ",\n";
  out += "  \"generator\": " + quoted(generator) + ",\n";
  out += "  \"routes\": [\n";
  for (size_t i = 0; i < suite.routes.size(); ++i) {
    const Route& r = suite.routes[i];
    out += "    {\n";
    out += "      \"id\": " + quoted(r.id) + ",\n";
    out += "      \"category\": " + quoted(r.category) + ",\n";
    out += "      \"terrain\": {\"preset\": " + quoted(r.terrain.preset) + ", \"seed\": " + std::to_string(r.terrain.seed) +
           ", \"params\": " + r.terrain.params.dump() + "},\n";
    out += "      \"start\": {\"x\": " + number(r.start.x, 2) + ", \"y\": " + number(r.start.y, 2) +
           ", \"yaw\": " + number(r.start.yaw, 4) + "},\n";
    out += "      \"goal\": {\"x\": " + number(r.goal.x, 2) + ", \"y\": " + number(r.goal.y, 2) + "},\n";
    out += "      \"goal_radius\": " + number(r.goal_radius, 2) + ",\n";
    out += "      \"time_limit_s\": " + number(r.time_limit_s, 1) + ",\n";
    out += "      \"length_m\": " + number(r.length(), 2) + ",\n";
    out += "      \"reference_path\": [";
    for (size_t k = 0; k < r.reference_path.size(); ++k) {
      out += k % 6 == 0 ? "\n        " : " ";
      out += '[';
      out += number(r.reference_path[k].x, 2);
      out += ", ";
      out += number(r.reference_path[k].y, 2);
      out += ']';
      if (k + 1 < r.reference_path.size()) out += ",";
    }
    out += "\n      ]\n";
    out += i + 1 < suite.routes.size() ? "    },\n" : "    }\n";
  }
  out += "  ]\n}\n";
  return out;
}

Suite generate_suite(const std::string& name, int max_routes) {
  const GeneratorSpec g = load_generator();
  for (const auto& s : g.suites)
    if (s.name == name) return build_suite(s, g.options, max_routes);
  std::vector<std::string> names;
  for (const auto& s : g.suites) names.push_back(s.name);
  throw InputError(data_path("scenarios/generator.json").string() + ": no suite \"" + name + "\" (known: " + join(names) + ")");
}

std::vector<fs::path> generate_suites(const fs::path& out_dir, const fs::path& spec) {
  const GeneratorSpec g = load_generator(spec);
  const fs::path dir = out_dir.empty() ? data_path("scenarios") : out_dir;
  std::vector<fs::path> written;
  for (const auto& s : g.suites) {
    const fs::path file = dir / (s.name + ".json");
    write_file_atomic(file, suite_to_json(build_suite(s, g.options, -1),
                                          spec.empty() ? "scenarios/generator.json" : spec.string()));
    written.push_back(file);
  }
  return written;
}

Suite generate_custom_suite(const SuiteRequest& request) {
  if (!usable_suite_name(request.name))
    throw InputError("suite name \"" + request.name + "\": not usable (it must be non-empty, not \"generator\", and "
                     "without '/', '\\' or '.')");
  if (request.count < 1 || request.count > kMaxSuiteRoutes)
    throw InputError("a suite needs 1 to " + std::to_string(kMaxSuiteRoutes) + " routes, not " + std::to_string(request.count));
  const GeneratorSpec g = load_generator();
  std::vector<std::string> categories;
  for (const auto& s : g.suites) {
    if (s.category != request.category) {
      categories.push_back(s.category);
      continue;
    }
    SuiteSpec spec = s;
    spec.name = request.name;
    spec.count = request.count;
    spec.first_seed = request.first_seed;
    spec.where = "suite \"" + request.name + "\" (category " + request.category + ", first seed " +
                 std::to_string(request.first_seed) + ")";
    return build_suite(spec, g.options, -1);
  }
  throw InputError("category \"" + request.category + "\": " + data_path("scenarios/generator.json").string() +
                   " has no suite of it (categories: " + join(categories) + ")");
}

}  // namespace offroad
