// The command line's contract for bad input: one clear line naming the culprit, exit code 2, and no
// result file left behind.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "../command.h"

namespace {

namespace fs = std::filesystem;
using offroad::test::CommandResult;
using offroad::test::expect_input_error;
using offroad::test::run;
using offroad::test::temp_dir;

TEST(Cli, UnknownControllerSuiteAndIndex) {
  expect_input_error(run("eval --controller nosuch --suite hybrid"), "unknown controller \"nosuch\"");
  expect_input_error(run("eval --controller pid --suite nosuch"), "nosuch");
  expect_input_error(run("terrain --suite hybrid --index 99 --png /tmp/x.png"), "--index 99");
  expect_input_error(run("eval --controller pid --suite hybrid --repeats 0"), "--repeats");
  expect_input_error(run("eval --controller pid --suite hybrid --routes 999"), "--routes 999");
  expect_input_error(run("eval --controller pid --suite hybrid --bogus-flag"), "bogus");
  expect_input_error(run("eval --controller pid --suite hybrid --decision-limit -1"), "--decision-limit");
  expect_input_error(run("table --rows core --decision-limit abc"), "--decision-limit");
  expect_input_error(run("train teacher --teacher-base spline"), "--teacher-base must be none or pid");
  expect_input_error(run("train tadpo --teacher-base pid"), "--teacher-base applies to the teacher only");
  expect_input_error(run("train teacher --student-base pid"), "--student-base applies to the student methods");
  expect_input_error(run("train sac --student-base pid"), "--student-base is not available for sac");
  expect_input_error(run("train ppo --student-base spline"), "--student-base must be none or pid");
  expect_input_error(run("train ppo --student-sensor lidar"), "--student-sensor must be depth or height_patch");
  expect_input_error(run("train sac+teacher --student-sensor height_patch"), "--student-sensor is not available");
}

TEST(Cli, BadControllerConfigNamesTheParameter) {
  expect_input_error(run("eval --controller pid --suite hybrid --config '{\"tracker_cruise_speed\": 99}'"),
                     "tracker_cruise_speed");
  expect_input_error(run("eval --controller pid --suite hybrid --config '{\"no_such_param\": 1}'"), "no_such_param");
  expect_input_error(run("eval --controller pid --suite hybrid --config '{broken'"), "--config");
}

TEST(Cli, MalformedSuiteFilesNameFileAndField) {
  const fs::path dir = temp_dir("cli_suites");
  {
    std::ofstream(dir / "syntax.json") << "{ \"name\": ";
  }
  expect_input_error(run("eval --controller pid --suite " + (dir / "syntax.json").string()), "syntax.json");
  // a real suite with one value out of range
  std::ifstream in("scenarios/hybrid.json");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto pos = text.find("\"goal_radius\"");
  ASSERT_NE(pos, std::string::npos);
  const auto colon = text.find(':', pos);
  const auto end = text.find_first_of(",}", colon);
  text.replace(colon + 1, end - colon - 1, " -3");
  {
    std::ofstream(dir / "range.json") << text;
  }
  const fs::path out = dir / "out";
  const CommandResult r = run("eval --controller pid --suite " + (dir / "range.json").string() + " --out " + out.string());
  expect_input_error(r, "goal_radius");
  EXPECT_NE(r.output.find("range.json"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out / "summary.json"));
  EXPECT_FALSE(fs::exists(out / "episodes.jsonl"));
}

TEST(Cli, VehicleModelThatFailsToCompileShowsMujocosMessage) {
  const fs::path dir = temp_dir("cli_data");
  for (const char* sub : {"models", "scenarios", "terrains", "baselines"})
    fs::copy(sub, dir / sub, fs::copy_options::recursive);
  {
    std::ofstream(dir / "models" / "vehicle.xml", std::ios::app) << "<unclosed";
  }
  const CommandResult r = run("eval --controller pid --suite hybrid --routes 1", "OFFROAD_DATA_DIR=" + dir.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("offroad: error:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("vehicle"), std::string::npos) << r.output;
}

TEST(Cli, ListShowsControllersSuitesAndPresets) {
  const CommandResult r = run("list");
  EXPECT_EQ(r.code, 0) << r.output;
  for (const char* name : {"pid", "straight", "hybrid", "obstacles", "slopes", "train", "flat"})
    EXPECT_NE(r.output.find(name), std::string::npos) << name << " missing from: " << r.output;
}

// CLI11's own conversions wrap "-1" and "1e23" into seeds and let "nan" through a range check, so
// every numeric flag must state and enforce its range. The table and train cases name a row or a
// method that does not exist: what must come first is the numeric flag's error.
TEST(Cli, NumericFlagsAreCheckedAgainstTheirRanges) {
  const std::string eval = "eval --controller pid --suite hybrid --routes 1 ";
  const std::string seeds = ": expected an integer in [0, 18446744073709551615]";
  expect_input_error(run(eval + "--seed -1"), "--seed -1" + seeds);
  expect_input_error(run(eval + "--seed 18446744073709551616"), "--seed 18446744073709551616" + seeds);
  expect_input_error(run(eval + "--seed 1e23"), "--seed 1e23" + seeds);
  // the second repeat's seed would wrap to 0
  expect_input_error(run(eval + "--seed 18446744073709551615 --repeats 2"),
                     "--seed 18446744073709551615 with --repeats 2: the last seed");
  expect_input_error(run("eval --controller pid --suite hybrid --routes -1"), "--routes -1: expected an integer in [1, 100000]");
  expect_input_error(run(eval + "--repeats 1.5"), "--repeats 1.5: expected an integer in [1, 100000]");
  expect_input_error(run(eval + "--jobs 0"), "--jobs 0: expected an integer in [1, 4096]");
  expect_input_error(run(eval + "--decision-limit nan"), "--decision-limit nan: expected a finite number in [0, 1e+06]");
  expect_input_error(run(eval + "--videos /nonexistent --width 1e3"), "--width 1e3: expected an integer in [64, 1280]");
  expect_input_error(run("table --rows nosuch --seed 1e23"), "--seed 1e23" + seeds);
  expect_input_error(run("table --rows nosuch --decision-limit nan"), "--decision-limit nan");
  expect_input_error(run("table --rows nosuch --routes -1"), "--routes -1");
  expect_input_error(run("render --controller nosuch --suite hybrid --index 0 --out /nonexistent/a.mp4 --max-seconds nan"),
                     "--max-seconds nan: expected a finite number in [0, 7200]");
  expect_input_error(run("render --controller nosuch --suite hybrid --index 0 --out /nonexistent/a.mp4 --seed -1"),
                     "--seed -1" + seeds);
  expect_input_error(run("terrain --suite hybrid --index -1 --png /nonexistent/a.png"), "--index -1: expected an integer in [0, 99999]");
  expect_input_error(run("terrain --suite hybrid --index 0 --png /nonexistent/a.png --scale inf"),
                     "--scale inf: expected a finite number in [0.25, 20]");
  expect_input_error(run("train nosuch --seed -1"), "--seed -1" + seeds);
  expect_input_error(run("scenarios generate --category hybrid --routes 0 --first-seed 5 --out /nonexistent"),
                     "--routes 0: expected an integer in [1, 100000]");
  expect_input_error(run("scenarios generate --category hybrid --routes 1 --first-seed -5 --out /nonexistent"),
                     "--first-seed -5" + seeds);
}

// nlohmann::json keeps the last of two equal keys, so a config that sets a parameter twice would
// silently use one of them.
TEST(Cli, ConfigMustBeOneJsonObjectWithoutDuplicateKeys) {
  const std::string eval = "eval --controller pid --suite hybrid --routes 1 --config ";
  expect_input_error(run(eval + "'{\"tracker_cruise_speed\": 3, \"tracker_cruise_speed\": 4}'"),
                     "--config: duplicate key \"tracker_cruise_speed\" on line 1 (first on line 1)");
  const fs::path file = temp_dir("cli_config") / "pid.json";
  {
    std::ofstream(file) << "{\n  \"tracker_cruise_speed\": 3,\n  \"tracker_cruise_speed\": 4\n}\n";
  }
  expect_input_error(run(eval + file.string()),
                     file.string() + ": duplicate key \"tracker_cruise_speed\" on line 3 (first on line 2)");
  expect_input_error(run(eval + "'[1,2]'"), "--config: expected a JSON object or a file, got array");
  expect_input_error(run(eval + "no_such_config.json"), "--config no_such_config.json: expected a JSON object or a file");
}

// A route that starts on its goal would load and count as an instant success.
TEST(Cli, DegenerateSuiteRouteIsRefusedOnLoad) {
  std::ifstream in("scenarios/hybrid.json");
  nlohmann::json suite = nlohmann::json::parse(in);
  auto& route = suite["routes"][0];
  route["goal"] = {{"x", route["start"]["x"]}, {"y", route["start"]["y"]}};
  route["reference_path"] = {{route["start"]["x"], route["start"]["y"]}, {route["start"]["x"], route["start"]["y"]}};
  route["length_m"] = 0.0;
  const fs::path dir = temp_dir("cli_degenerate");
  {
    std::ofstream(dir / "zero.json") << suite.dump(1);
  }
  const CommandResult r = run("eval --controller pid --suite " + (dir / "zero.json").string() + " --routes 1 --out " +
                              (dir / "out").string());
  expect_input_error(r, "zero.json: routes[0].goal: the start is 0.00 m from the goal, within goal_radius");
  EXPECT_FALSE(fs::exists(dir / "out" / "episodes.jsonl"));
}

std::string file_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Without --out, `scenarios generate` used to rewrite the bundled suites in place.
TEST(Cli, ScenariosGenerateNeedsOutOrInPlace) {
  const fs::path data = temp_dir("cli_generate_data");
  for (const char* sub : {"models", "scenarios", "terrains"}) fs::copy(sub, data / sub, fs::copy_options::recursive);
  const auto written = fs::last_write_time(data / "scenarios" / "hybrid.json");
  const CommandResult r = run("scenarios generate", "OFFROAD_DATA_DIR=" + data.string());
  expect_input_error(r, "scenarios generate: give --out DIR (or --in-place");
  EXPECT_EQ(fs::last_write_time(data / "scenarios" / "hybrid.json"), written);
  expect_input_error(run("scenarios generate --in-place --out x"), "excludes --in-place");
  expect_input_error(run("scenarios generate --category hybrid --routes 1 --first-seed 1 --in-place"),
                     "give --out DIR, not --in-place");
  // the existing form still reproduces every bundled suite byte for byte
  const fs::path out = temp_dir("cli_generate_out");
  const CommandResult all = run("scenarios generate --out " + out.string());
  ASSERT_EQ(all.code, 0) << all.output;
  for (const char* name : {"hybrid", "obstacles", "slopes", "train"})
    EXPECT_EQ(file_text(out / (std::string(name) + ".json")), file_text(fs::path("scenarios") / (std::string(name) + ".json")))
        << name;
}

// One command makes a new suite that --suite FILE takes as it is: no copied data folder and no
// OFFROAD_DATA_DIR (the terrain presets resolve from the bundled data).
TEST(Cli, ScenariosGenerateWritesOneNewSuite) {
  const fs::path out = temp_dir("cli_new_suite");
  const std::string bare = "cd " + out.string() + " && env -u OFFROAD_DATA_DIR";
  const CommandResult g = run("scenarios generate --category obstacles --routes 2 --first-seed 7000 --out " + out.string(), bare);
  ASSERT_EQ(g.code, 0) << g.output;
  const fs::path file = out / "obstacles-7000.json";
  ASSERT_TRUE(fs::exists(file)) << g.output;
  EXPECT_NE(g.output.find("use it with --suite " + file.string()), std::string::npos) << g.output;
  const nlohmann::json suite = nlohmann::json::parse(file_text(file));
  EXPECT_EQ(suite["name"], "obstacles-7000");
  EXPECT_EQ(suite["category"], "obstacles");
  ASSERT_EQ(suite["routes"].size(), 2u);
  EXPECT_EQ(suite["routes"][1]["id"], "obstacles-7000-02");
  EXPECT_GE(suite["routes"][0]["terrain"]["seed"].get<uint64_t>(), 7000u);
  const CommandResult e = run("eval --controller straight --suite " + file.string() + " --routes 1 --out " +
                              (out / "run").string(), bare);
  ASSERT_EQ(e.code, 0) << e.output;
  EXPECT_NE(e.output.find("straight on obstacles-7000: 1 episodes"), std::string::npos) << e.output;
  expect_input_error(run("scenarios generate --category obstacles --out " + out.string()),
                     "give --routes N and --first-seed S too");
  expect_input_error(run("scenarios generate --category moon --routes 1 --first-seed 1 --out " + out.string()),
                     "category \"moon\"");
}

TEST(Cli, ListShowsAControllersParameters) {
  const CommandResult r = run("list --controller pid");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto line_start = r.output.find("  tracker_cruise_speed ");
  ASSERT_NE(line_start, std::string::npos) << r.output;
  const std::string line = r.output.substr(line_start, r.output.find('\n', line_start) - line_start);
  // type, default, range and description
  for (const char* part : {"number", "[", "]", "speed"}) EXPECT_NE(line.find(part), std::string::npos) << line;
  expect_input_error(run("list --controller nosuch"), "unknown controller \"nosuch\" (known:");
}

TEST(Cli, HelpShowsDefaultsAndRanges) {
  for (const char* command : {"eval", "table"}) {
    const CommandResult r = run(std::string(command) + " --help");
    ASSERT_EQ(r.code, 0) << r.output;
    for (const char* part : {"--routes INT=all", "--seed UINT=0", "--repeats INT=1", "an integer in [1, 100000]",
                             "an integer in [0, 18446744073709551615]"})
      EXPECT_NE(r.output.find(part), std::string::npos) << command << ": " << part << " missing from:\n" << r.output;
  }
  EXPECT_NE(run("eval --help").output.find("--jobs INT=1"), std::string::npos);
  EXPECT_NE(run("table --help").output.find("--jobs INT=2"), std::string::npos);
}

// Route ids count from 01 while --index counts from 0: --route takes the id, and both say which
// route they picked.
TEST(Cli, RouteByIdAgreesWithIndex) {
  const fs::path dir = temp_dir("cli_route_id");
  const CommandResult by_id = run("terrain --suite obstacles --route obstacles-03 --png " + (dir / "a.png").string());
  ASSERT_EQ(by_id.code, 0) << by_id.output;
  const CommandResult by_index = run("terrain --suite obstacles --index 2 --png " + (dir / "b.png").string());
  ASSERT_EQ(by_index.code, 0) << by_index.output;
  EXPECT_NE(by_id.output.find("(obstacles-03,"), std::string::npos) << by_id.output;
  EXPECT_NE(by_index.output.find("(obstacles-03,"), std::string::npos) << by_index.output;
  EXPECT_EQ(file_text(dir / "a.png"), file_text(dir / "b.png"));
  expect_input_error(run("terrain --suite obstacles --route obstacles-99 --png " + (dir / "c.png").string()),
                     "--route obstacles-99: suite \"obstacles\" has no such route (ids: obstacles-01, ");
  expect_input_error(run("terrain --suite obstacles --index 8 --png " + (dir / "c.png").string()),
                     "--index 8: suite \"obstacles\" has 8 routes, --index 0..7 (counting from 0: --index 0 is obstacles-01)");
  expect_input_error(run("terrain --suite obstacles --png " + (dir / "c.png").string()), "give --route ID or --index N");
  expect_input_error(run("terrain --suite obstacles --route obstacles-01 --index 0 --png " + (dir / "c.png").string()),
                     "excludes");
}

}  // namespace
