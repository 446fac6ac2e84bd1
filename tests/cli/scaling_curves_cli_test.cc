// `offroad scaling` through the built binary: a kept checkpoint evaluated on two short suites
// writes its files, and bad --runs values, folders and suites are named with exit 2.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "../command.h"
#include "../short_suite.h"
#include "../temp_dir.h"
#include "core/paths.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;
using test::expect_input_error;
using test::run;
using test::temp_dir;

TEST(ScalingCli, KeptCheckpointsOnTwoSuitesAndBadInputNamed) {
  const fs::path dir = temp_dir("scaling_curves_cli");
  const fs::path validation = test::write_short_suite({"val-short", 1, 10.5, 3.0}, dir / "val.json");
  const fs::path test_suite = test::write_short_suite({"test-short", 1, 12.0, 3.0}, dir / "test.json");
  const fs::path run_dir = dir / "run";
  fs::create_directories(run_dir / "checkpoints");
  fs::copy_file(data_path("baselines/bc/seed0/policy.ckpt"), run_dir / "checkpoints" / "policy-1000.ckpt");
  const std::string suites = " --validation " + validation.string() + " --suites " + test_suite.string();

  const test::CommandResult ok =
      run("scaling --runs bc=" + run_dir.string() + suites + " --references pid --out " + (dir / "s").string());
  ASSERT_EQ(ok.code, 0) << ok.output;
  EXPECT_NE(ok.output.find("| bc | 0 |"), std::string::npos) << ok.output;
  for (const char* file : {"s.md", "s.csv", "s.png", "s-hours.png"}) EXPECT_TRUE(fs::exists(dir / file)) << file;

  expect_input_error(run("scaling --runs bc" + suites + " --out " + (dir / "b").string()), "--runs bc: expected ROW=DIR");
  expect_input_error(run("scaling --runs bc=" + (dir / "none").string() + suites + " --out " + (dir / "b").string()),
                     (dir / "none").string() + ": no such run folder");
  expect_input_error(run("scaling --runs bc=" + run_dir.string() + " --validation hybrid-test --out " + (dir / "b").string()),
                     "never on test routes");
  expect_input_error(run("scaling --runs bc=" + run_dir.string() + suites + " --plateau-gain 2 --out " + (dir / "b").string()),
                     "--plateau-gain");
  EXPECT_FALSE(fs::exists(dir / "b-runs" / "runs")) << "no episode ran";
}

}  // namespace
}  // namespace offroad
