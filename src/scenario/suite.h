// Route suites: loading, saving and generating scenarios/<suite>.json.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "offroad/scenario.h"

namespace offroad {

/// Most routes a suite may have (and a generator spec may ask for).
inline constexpr int kMaxSuiteRoutes = 100000;
/// Longest time limit a route may have, in seconds.
inline constexpr double kMaxRouteTimeLimit = 7200.0;
/// Shortest reference path a route may have, in metres: shorter routes (start on the goal, say)
/// would measure nothing but an instant success. The generator's length_m range starts here too.
inline constexpr double kMinRouteLength = 10.0;

/// The seed of the random stream that draws a generated suite's route on the terrain of
/// `terrain_seed` (each terrain seed gets its own, so a route is fixed by its terrain seed).
uint64_t suite_route_seed(uint64_t terrain_seed);

/// Names of the suites found in data_dir()/scenarios, sorted (e.g. hybrid, obstacles, slopes, train).
std::vector<std::string> suite_names();

/// Loads a suite by name ("hybrid") or by path ("my/suite.json"). Throws InputError naming the file
/// and the field for anything malformed or out of range, and for degenerate routes: a start within
/// goal_radius of the goal, or a reference path shorter than kMinRouteLength.
Suite load_suite(const std::string& name_or_path);

/// Parses the text of a suite file; `name` stands for the file in error messages. Same checks and
/// errors as load_suite (which reads the file and calls this).
Suite parse_suite(const std::string& text, const std::string& name);

/// The canonical JSON text of a suite (stable key order and number formatting, so regenerated files
/// compare byte for byte); `generator` is what its "generator" field says it was made from.
std::string suite_to_json(const Suite& suite, const std::string& generator = "scenarios/generator.json");

/// Generates one suite described in data_dir()/scenarios/generator.json; with `max_routes` >= 0 only
/// its first routes (identical to the first routes of the full suite, since routes are drawn in order).
Suite generate_suite(const std::string& name, int max_routes = -1);

/// Regenerates every suite described in `spec` (by default, empty, data_dir()/scenarios/generator.json)
/// into `out_dir` (by default, empty, the data folder's scenarios/), returning the files written.
std::vector<std::filesystem::path> generate_suites(const std::filesystem::path& out_dir = {},
                                                   const std::filesystem::path& spec = {});

/// A new suite of `count` routes of one category, on terrain seeds counting up from `first_seed`:
/// the route options and terrains of the bundled suite of that category in generator.json (for
/// "train", its five terrain kinds). Route ids are <name>-01, <name>-02, ...
struct SuiteRequest {
  std::string name;
  std::string category;
  int count = 0;
  uint64_t first_seed = 0;
};
Suite generate_custom_suite(const SuiteRequest& request);

}  // namespace offroad
