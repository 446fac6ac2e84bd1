// The installable package: `cmake --install` this build into a fresh prefix, build examples/plugin
// out of tree against it with find_package(offroad CONFIG), and run the installed offroad with the
// plugin from outside the source tree, with no OFFROAD_DATA_DIR to point it at the data.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "../command.h"

namespace {

namespace fs = std::filesystem;
using offroad::test::CommandResult;
using offroad::test::shell;
using offroad::test::shell_quoted;

class InstalledPackage : public ::testing::Test {
 protected:
  void SetUp() override {
    char pattern[] = "/tmp/offroad-install-test-XXXXXX";
    ASSERT_NE(mkdtemp(pattern), nullptr);
    root_ = pattern;
    prefix_ = root_ / "prefix";
  }
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(root_, ignored);
  }
  fs::path root_, prefix_;
};

TEST_F(InstalledPackage, BuildsTheExamplePluginOutOfTreeAndEvaluatesIt) {
  const std::string cmake = OFFROAD_CMAKE_COMMAND;
  const CommandResult install =
      shell(shell_quoted(cmake) + " --install " + shell_quoted(OFFROAD_BUILD_DIR) + " --prefix " + shell_quoted(prefix_));
  ASSERT_EQ(install.code, 0) << install.output;

  // what a plugin author gets: the public headers only, the library, the package, the data
  EXPECT_TRUE(fs::exists(prefix_ / "include/offroad/controller.h"));
  EXPECT_TRUE(fs::exists(prefix_ / "include/offroad/version.h"));
  size_t installed_headers = 0;
  for (const auto& entry : fs::recursive_directory_iterator(prefix_ / "include"))
    if (entry.is_regular_file()) {
      ++installed_headers;
      EXPECT_EQ(entry.path().parent_path(), prefix_ / "include/offroad") << entry.path() << " leaks out";
    }
  EXPECT_GE(installed_headers, 8u);
  EXPECT_TRUE(fs::exists(prefix_ / "bin/offroad"));
  EXPECT_TRUE(fs::exists(prefix_ / "share/offroad/models/vehicle.xml"));
  EXPECT_TRUE(fs::exists(prefix_ / "share/offroad/scenarios/hybrid.json"));
  EXPECT_TRUE(fs::exists(prefix_ / "share/offroad/baselines/rows.json"));
  // the installed binary resolves the installed library, not the build tree's
  const CommandResult ldd = shell("ldd " + shell_quoted(prefix_ / "bin/offroad") + " | grep liboffroad");
  EXPECT_NE(ldd.output.find(prefix_.string()), std::string::npos) << ldd.output;

  const fs::path build = root_ / "plugin-build";
  const CommandResult configure =
      shell(shell_quoted(cmake) + " -S " + shell_quoted(fs::path(OFFROAD_SOURCE_DIR) / "examples/plugin") + " -B " + shell_quoted(build) +
            " -G " + shell_quoted(OFFROAD_CMAKE_GENERATOR) + " -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=" +
            shell_quoted(OFFROAD_CXX_COMPILER) + " -DCMAKE_PREFIX_PATH=" + shell_quoted(prefix_));
  ASSERT_EQ(configure.code, 0) << configure.output;
  const CommandResult compile = shell(shell_quoted(cmake) + " --build " + shell_quoted(build));
  ASSERT_EQ(compile.code, 0) << compile.output;
  const fs::path plugin = build / "libpure_pursuit.so";
  ASSERT_TRUE(fs::exists(plugin));

  // a suite only the installed data has: found only if the binary reads its own share/offroad
  fs::copy_file(prefix_ / "share/offroad/scenarios/hybrid.json", prefix_ / "share/offroad/scenarios/installed-only.json");
  const fs::path work = root_ / "work";
  fs::create_directories(work);
  const std::string run = "cd " + shell_quoted(work) + " && env -u OFFROAD_DATA_DIR -u OFFROAD_PLUGIN_PATH " +
                          shell_quoted(prefix_ / "bin/offroad");
  const CommandResult list = shell(run + " list --plugin " + shell_quoted(plugin));
  ASSERT_EQ(list.code, 0) << list.output;
  EXPECT_NE(list.output.find("pure-pursuit"), std::string::npos) << list.output;
  EXPECT_NE(list.output.find("installed-only"), std::string::npos) << list.output;

  const CommandResult eval = shell(run + " eval --plugin " + shell_quoted(plugin) +
                                   " --controller pure-pursuit --suite hybrid --routes 2 --jobs 2 --out out");
  ASSERT_EQ(eval.code, 0) << eval.output;
  std::ifstream in(work / "out/summary.json");
  ASSERT_TRUE(in) << eval.output;
  const nlohmann::json summary = nlohmann::json::parse(in);
  EXPECT_EQ(summary["controller"], "pure-pursuit");
  EXPECT_EQ(summary["suite"], "hybrid");
  EXPECT_EQ(summary["routes"], 2);
  EXPECT_EQ(summary["metrics"]["episodes"], 2);
  EXPECT_GT(summary["metrics"]["completion"]["mean"].get<double>(), 0.2) << summary.dump(2);
  EXPECT_GT(summary["metrics"]["time_per_decision_ms"]["mean"].get<double>(), 0.0);
}

}  // namespace
