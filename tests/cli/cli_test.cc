// The command line's contract for bad input: one clear line naming the culprit, exit code 2, and no
// result file left behind.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "command.h"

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

}  // namespace
