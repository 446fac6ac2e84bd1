// Controller plugins: loading into a registry, every error the loader reports, and plugin
// controllers used through the command line exactly like built-in ones.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/videoio.hpp>

#include "../command.h"
#include "harness/plugins.h"
#include "offroad/error.h"
#include "offroad/registry.h"
#include "offroad/version.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;

const fs::path kPluginDir = OFFROAD_TEST_PLUGIN_DIR;
const std::string kGood = (kPluginDir / "libpure_pursuit_intree.so").string();

using test::CommandResult;
using test::shell;

/// `offroad ARGS`, `env` (variable assignments) before it
CommandResult offroad(const std::string& args, const std::string& env = "") { return test::run(args, env); }

fs::path temp_dir(const std::string& name) { return test::temp_dir("plugin/" + name); }

nlohmann::json read_json(const fs::path& file) {
  std::ifstream in(file);
  return nlohmann::json::parse(in);
}

std::string load_error(const std::string& file, ControllerRegistry& registry) {
  try {
    load_plugin(file, registry);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(PluginLoader, RegistersTheExampleControllerWithItsFileAsOrigin) {
  ControllerRegistry registry;
  load_plugin(kGood, registry);
  ASSERT_TRUE(registry.contains("pure-pursuit"));
  EXPECT_EQ(registry.factory("pure-pursuit").origin, kGood);
  auto controller = registry.create("pure-pursuit", {{"cruise_speed", 4.5}});
  EXPECT_EQ(controller->name(), "pure-pursuit");
  EXPECT_DOUBLE_EQ(controller->parameters().get_number("cruise_speed"), 4.5);
  // the plugin's declared parameters are checked by the library's one Parameters implementation
  try {
    registry.create("pure-pursuit", {{"cruise_speed", 99.0}});
    FAIL() << "an out-of-range parameter was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cruise_speed"), std::string::npos) << e.what();
  }
}

TEST(PluginLoader, ThePluginDrivesARouteThroughThePublicInterface) {
  ControllerRegistry registry;
  load_plugin(kGood, registry);
  auto controller = registry.create("pure-pursuit");
  Route route;
  route.start = {0, 0, 0};
  route.goal = {100, 0};
  route.reference_path = {{0, 0}, {50, 0}, {100, 0}};
  EpisodeContext context;
  context.route = &route;
  controller->reset(context);
  Observation obs;
  obs.state.pose = {10, 3, 0};  // left of a path along +x: steer right, speed up from rest
  const Action a = controller->act(obs);
  EXPECT_LT(a.steer, 0.0);
  EXPECT_GT(a.throttle, 0.0);
  const PlanView plan = controller->plan_view();
  EXPECT_GE(plan.waypoints.size(), 6u);  // every 20 m over 100 m, and the goal
  ASSERT_EQ(plan.predicted_path.size(), 1u);
  EXPECT_GT(plan.predicted_path[0].x, 10.0);
}

TEST(PluginLoader, EachBrokenPluginIsRefusedWithItsFileNamed) {
  struct Case {
    std::string file, needle;
  };
  const Case cases[] = {
      {(kPluginDir / "libwrong_abi.so").string(), "built against ABI \"offroad-abi-0-gcc4\""},
      {(kPluginDir / "libprevious_abi.so").string(),
       "built against ABI \"offroad-abi-1-gcc" + std::to_string(__GNUC__) + "\", this offroad is \"" + kAbiTag},
      {(kPluginDir / "libno_entry_point.so").string(), "missing entry point"},
      {(kPluginDir / "libduplicate_name.so").string(), "\"pid\" is already registered by built-in"},
      {(kPluginDir / "libregisters_nothing.so").string(), "registered no controllers"},
      {(kPluginDir / "libnot_a_library.so").string(), "cannot load"},
      {(kPluginDir / "libabsent.so").string(), "no such file"},
  };
  for (const Case& c : cases) {
    ControllerRegistry registry;
    registry.add({"pid", "stands in for the built-in", [] { return std::unique_ptr<Controller>(); }});
    const std::string message = load_error(c.file, registry);
    EXPECT_NE(message.find("plugin " + c.file + ": "), std::string::npos) << c.file << ": " << message;
    EXPECT_NE(message.find(c.needle), std::string::npos) << c.file << ": " << message;
    // a refused plugin leaves the registry as it was
    EXPECT_EQ(registry.factories().size(), 1u) << c.file;
  }
}

TEST(PluginLoader, TheSamePluginTwiceIsADuplicateName) {
  ControllerRegistry registry;
  load_plugin(kGood, registry);
  const fs::path copy = temp_dir("twice") / "libcopy.so";
  fs::copy_file(kGood, copy);
  const std::string message = load_error(copy.string(), registry);
  EXPECT_NE(message.find(copy.string()), std::string::npos) << message;
  EXPECT_NE(message.find("already registered by " + kGood), std::string::npos) << message;
}

TEST(PluginLoader, PluginPathListsFilesAndFolders) {
  const fs::path dir = temp_dir("path");
  fs::copy_file(kGood, dir / "libb.so");
  fs::copy_file(kGood, dir / "liba.so");
  std::ofstream(dir / "notes.txt") << "ignored";
  const std::string value = "/some/file.so::" + dir.string();
  setenv("OFFROAD_PLUGIN_PATH", value.c_str(), 1);
  const std::vector<std::string> found = plugins_from_environment();
  unsetenv("OFFROAD_PLUGIN_PATH");
  const std::vector<std::string> expected = {"/some/file.so", (dir / "liba.so").string(), (dir / "libb.so").string()};
  EXPECT_EQ(found, expected);
  EXPECT_TRUE(plugins_from_environment().empty());
}

TEST(PluginCli, BrokenPluginsExitWithCodeTwoNamingTheFile) {
  for (const char* name : {"libwrong_abi.so", "libprevious_abi.so", "libno_entry_point.so", "libduplicate_name.so", "libnot_a_library.so"}) {
    const std::string file = (kPluginDir / name).string();
    for (const std::string& command :
         {"list --plugin " + file, "eval --controller pid --suite hybrid --routes 1 --plugin " + file}) {
      const CommandResult r = offroad(command);
      EXPECT_EQ(r.code, 2) << command << "\n" << r.output;
      EXPECT_NE(r.output.find("offroad: error: plugin " + file), std::string::npos) << command << "\n" << r.output;
    }
  }
  const CommandResult env = offroad("list", "OFFROAD_PLUGIN_PATH=" + (kPluginDir / "libwrong_abi.so").string());
  EXPECT_EQ(env.code, 2) << env.output;
  EXPECT_NE(env.output.find("libwrong_abi.so"), std::string::npos) << env.output;
}

TEST(PluginCli, ListShowsPluginControllersFromOptionAndEnvironment) {
  const CommandResult by_option = offroad("list --plugin " + kGood);
  ASSERT_EQ(by_option.code, 0) << by_option.output;
  EXPECT_NE(by_option.output.find("pure-pursuit"), std::string::npos) << by_option.output;
  EXPECT_NE(by_option.output.find("[" + kGood + "]"), std::string::npos) << by_option.output;
  EXPECT_NE(by_option.output.find("  pid "), std::string::npos) << by_option.output;

  const CommandResult by_env = offroad("list", "OFFROAD_PLUGIN_PATH=" + kGood);
  ASSERT_EQ(by_env.code, 0) << by_env.output;
  EXPECT_NE(by_env.output.find("pure-pursuit"), std::string::npos) << by_env.output;
  // named both ways, it is loaded once (no duplicate-name error)
  const CommandResult both = offroad("list --plugin " + kGood, "OFFROAD_PLUGIN_PATH=" + kGood);
  EXPECT_EQ(both.code, 0) << both.output;
}

TEST(PluginCli, EvalConfiguresAndTimesAPluginControllerLikeABuiltIn) {
  const fs::path out = temp_dir("eval");
  const CommandResult r = offroad("eval --plugin " + kGood +
                                  " --controller pure-pursuit --suite hybrid --routes 1 --config '{\"cruise_speed\": 5}'"
                                  " --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  const nlohmann::json summary = read_json(out / "summary.json");
  EXPECT_EQ(summary["controller"], "pure-pursuit");
  EXPECT_DOUBLE_EQ(summary["controller_config"]["cruise_speed"].get<double>(), 5.0);
  EXPECT_EQ(summary["metrics"]["episodes"], 1);
  EXPECT_GT(summary["metrics"]["time_per_decision_ms"]["mean"].get<double>(), 0.0);
  EXPECT_GT(summary["metrics"]["completion"]["mean"].get<double>(), 0.2);

  const CommandResult bad = offroad("eval --plugin " + kGood +
                                    " --controller pure-pursuit --suite hybrid --config '{\"lookahead\": 3}'");
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("lookahead"), std::string::npos) << bad.output;
}

TEST(PluginCli, ARunRecordsItsPluginsAndAResumeWithoutThemSaysWhatToPass) {
  const fs::path out = temp_dir("resume");
  const std::string eval = "eval --controller pure-pursuit --suite hybrid --routes 1 ";
  ASSERT_EQ(offroad(eval + "--plugin " + kGood + " --out " + out.string()).code, 0);
  const std::string path = fs::absolute(kGood).lexically_normal().string();
  const nlohmann::json plugins = read_json(out / "run.json")["run"]["plugins"];
  ASSERT_EQ(plugins.size(), 1u) << plugins.dump();
  EXPECT_EQ(plugins[0]["path"], path);
  EXPECT_EQ(plugins[0]["abi_tag"], kAbiTag);
  EXPECT_EQ(plugins[0]["controllers"], nlohmann::json::array({"pure-pursuit"}));
  EXPECT_EQ(plugins[0]["fnv1a64"].get<std::string>().size(), 16u);
  const CommandResult resumed = offroad(eval + "--resume " + out.string());
  EXPECT_EQ(resumed.code, 2) << resumed.output;
  EXPECT_NE(resumed.output.find("controller \"pure-pursuit\" came from the plugin " + path), std::string::npos)
      << resumed.output;
  EXPECT_NE(resumed.output.find("continue with --plugin " + path), std::string::npos) << resumed.output;
  const CommandResult with_plugin = offroad(eval + "--plugin " + kGood + " --resume " + out.string());
  EXPECT_EQ(with_plugin.code, 0) << with_plugin.output;
}

TEST(PluginCli, APluginControllerIsATableRow) {
  const fs::path out = temp_dir("table");
  const fs::path rows = out / "my_rows.json";
  std::ofstream(rows) << R"json({"rows": [{"name": "pure-pursuit", "label": "Pure pursuit (plugin)",
                               "controller": "pure-pursuit", "config": {"cruise_speed": 5}, "sets": ["mine"]}]})json";
  const CommandResult r = offroad("table --plugin " + kGood + " --rows-file " + rows.string() +
                                  " --rows mine --routes 1 --jobs 1 --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("| Pure pursuit (plugin) |"), std::string::npos) << r.output;
  const nlohmann::json table = read_json(out / "mine.json");
  ASSERT_EQ(table["rows"].size(), 1u);
  EXPECT_EQ(table["rows"][0]["controller"], "pure-pursuit");
  EXPECT_FALSE(table["rows"][0].contains("error")) << table["rows"][0].dump();
  EXPECT_EQ(table["rows"][0]["categories"].size(), 3u);

  std::ofstream(rows) << R"({"rows": [{"name": "pid", "controller": "pure-pursuit"}]})";
  const CommandResult clash = offroad("table --plugin " + kGood + " --rows-file " + rows.string() +
                                      " --rows pid --routes 1 --out " + out.string());
  EXPECT_EQ(clash.code, 2) << clash.output;
  EXPECT_NE(clash.output.find("my_rows.json: row \"pid\""), std::string::npos) << clash.output;
}

TEST(PluginCli, RenderDrawsAPluginController) {
  const fs::path out = temp_dir("render") / "pp.mp4";
  const CommandResult r = offroad("render --plugin " + kGood +
                                  " --controller pure-pursuit --suite hybrid --index 0 --width 192 --height 108"
                                  " --max-seconds 3 --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  cv::VideoCapture capture(out.string());
  ASSERT_TRUE(capture.isOpened());
  int frames = 0;
  for (cv::Mat f; capture.read(f);) ++frames;
  EXPECT_GE(frames, 30);
}

TEST(PluginCli, CompareAndEvaluationVideosTakePluginControllers) {
  const fs::path dir = temp_dir("videos");
  const fs::path both = dir / "pid_vs_pp.mp4";
  const CommandResult r = offroad("render --plugin " + kGood + " --compare pid,pure-pursuit --suite hybrid --index 0"
                                  " --width 128 --height 72 --view top --max-seconds 1 --out " + both.string());
  ASSERT_EQ(r.code, 0) << r.output;
  cv::VideoCapture capture(both.string());
  ASSERT_TRUE(capture.isOpened());
  EXPECT_EQ(capture.get(cv::CAP_PROP_FRAME_WIDTH), 256);
  EXPECT_EQ(capture.get(cv::CAP_PROP_FRAME_HEIGHT), 72);

  const CommandResult eval = offroad("eval --plugin " + kGood + " --controller pure-pursuit --suite hybrid --routes 1"
                                     " --videos " + (dir / "all").string() + " --width 128 --height 72");
  ASSERT_EQ(eval.code, 0) << eval.output;
  const nlohmann::json index = read_json(dir / "all" / "videos.json");
  ASSERT_EQ(index["videos"].size(), 1u);
  EXPECT_TRUE(fs::exists(dir / "all" / index["videos"][0]["file"].get<std::string>()));

  // bad video options are refused before anything runs
  for (const char* args : {"render --compare pid --suite hybrid --index 0 --out x.mp4",
                           "render --controller pid --compare pid,straight --suite hybrid --index 0 --out x.mp4",
                           "render --controller pid --suite hybrid --index 0 --view side --out x.mp4",
                           "eval --controller pid --suite hybrid --videos v --videos-of some"}) {
    const CommandResult bad = offroad(args);
    EXPECT_EQ(bad.code, 2) << args << "\n" << bad.output;
  }
  EXPECT_FALSE(fs::exists("x.mp4"));
  EXPECT_FALSE(fs::exists("v"));
}

}  // namespace
}  // namespace offroad
