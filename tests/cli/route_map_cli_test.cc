// `offroad terrain --runs`: the driven paths of evaluation runs over their routes' terrain, the
// picture for diagnosing failures (docs/harness.md), through the built binary.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "../command.h"
#include "../short_suite.h"
#include "../temp_dir.h"
#include "core/paths.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;
using test::CommandResult;
using test::expect_input_error;
using test::run;
using test::temp_dir;

// Marks the episode on `route` as stuck (the PID tracker drives every short route to its goal).
void fail_route(const fs::path& run_dir, const std::string& route) {
  std::ifstream in(run_dir / "episodes.jsonl");
  std::ostringstream out;
  for (std::string line; std::getline(in, line);) {
    nlohmann::json j = nlohmann::json::parse(line);
    if (j["route"] == route) j["outcome"] = "stuck";
    out << j.dump() << "\n";
  }
  std::ofstream(run_dir / "episodes.jsonl") << out.str();
}

TEST(RouteMapCli, DrawsTheRunsPathsOnEveryRouteOrOnlyWhereOneFailed) {
  const fs::path dir = temp_dir("route_map_cli");
  const fs::path suite = test::write_short_suite({"map-short", 3, 10.5, 3.0}, dir / "short.json");
  for (const char* name : {"a", "b"}) {
    const CommandResult r = run("eval --controller pid --suite " + suite.string() + " --out " + (dir / name).string());
    ASSERT_EQ(r.code, 0) << r.output;
  }
  const std::string base = "terrain --suite " + suite.string() + " --runs " + (dir / "a").string() + " " +
                           (dir / "b").string() + " --png ";

  CommandResult r = run(base + (dir / "all.png").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("(3 route(s), 2 run(s))"), std::string::npos) << r.output;
  EXPECT_GT(fs::file_size(dir / "all.png"), 1000u);

  r = run(base + (dir / "none.png").string() + " --failures");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("no failed episodes in 2 run(s)"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "none.png"));

  fail_route(dir / "b", "short-2");
  r = run(base + (dir / "failed.png").string() + " --failures");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("(1 route(s), 2 run(s))"), std::string::npos) << r.output;
  r = run(base + (dir / "one.png").string() + " --route short-2");
  ASSERT_EQ(r.code, 0) << r.output;
  // the same single panel either way
  EXPECT_EQ(read_file(dir / "failed.png"), read_file(dir / "one.png"));

  expect_input_error(run("terrain --suite hybrid --runs " + (dir / "a").string() + " --png " + (dir / "x.png").string()),
                     "episodes of suite \"map-short\", not of --suite hybrid");
  expect_input_error(run("terrain --suite hybrid --runs " + dir.string() + " --png " + (dir / "x.png").string()),
                     "no episodes.jsonl there");
  expect_input_error(run("terrain --suite hybrid --index 0 --failures --png " + (dir / "x.png").string()),
                     "--failures needs --runs");
}

}  // namespace
}  // namespace offroad
