// `offroad render` and `offroad eval --videos` report their progress on stderr, as `eval` does.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "../command.h"

namespace {

namespace fs = std::filesystem;
using offroad::test::CommandResult;
using offroad::test::shell;
using offroad::test::temp_dir;

// What `offroad ARGS` writes to stderr (its stdout discarded), and its exit code.
CommandResult run_stderr(const std::string& args) {
  return shell("(" + std::string(OFFROAD_BINARY) + " " + args + " 2>&1 1>/dev/null)");
}

int count(const std::string& text, const std::string& needle) {
  int n = 0;
  for (size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + 1)) ++n;
  return n;
}

TEST(CliVideo, RenderReportsEachTenthOfTheEpisode) {
  const fs::path out = temp_dir("cli_video/render") / "pid.mp4";
  const CommandResult r = run_stderr("render --controller pid --suite hybrid --index 0 --max-seconds 3 --width 128 "
                                     "--height 72 --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(out));
  // the episode times out at 3 s: a line at 0.3 s, 0.6 s, ... 2.7 s, the outcome on stdout
  EXPECT_EQ(count(r.output, " s simulated, "), 9) << r.output;
  EXPECT_NE(r.output.find("[10%] pid hybrid-"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(" seed 0: 1.5 of 3 s simulated, 15 frames  eta "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("[90%] pid "), std::string::npos) << r.output;
}

TEST(CliVideo, CompareReportsBothSides) {
  const fs::path out = temp_dir("cli_video/compare") / "both.mp4";
  const CommandResult r = run_stderr("render --compare pid,straight --suite hybrid --index 0 --max-seconds 1 "
                                     "--width 128 --height 72 --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(count(r.output, "] pid hybrid-"), 9) << r.output;
  EXPECT_EQ(count(r.output, "] straight hybrid-"), 9) << r.output;
}

TEST(CliVideo, EvalVideosReportsEachVideo) {
  const fs::path dir = temp_dir("cli_video/eval");
  const CommandResult r = run_stderr("eval --controller straight --suite hybrid --routes 2 --jobs 2 --width 128 "
                                     "--height 72 --videos " + (dir / "videos").string());
  ASSERT_EQ(r.code, 0) << r.output;
  // the evaluation's own lines, then one per finished video naming its file
  EXPECT_EQ(count(r.output, "/2] straight hybrid-"), 2) << r.output;
  EXPECT_EQ(count(r.output, "/2] video straight hybrid-"), 2) << r.output;
  EXPECT_NE(r.output.find("[2/2] video straight "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(" -> " + (dir / "videos").string() + "/hybrid-"), std::string::npos) << r.output;
}

}  // namespace
