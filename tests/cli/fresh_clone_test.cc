// A new user's first `offroad table` in a fresh clone, into the default output folder: the checkout
// must stay clean. The committed reference results (results/) carry the timings of the machine that
// made them, so a run that rewrote them would read as an edit of the project's results.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "../command.h"

namespace {

namespace fs = std::filesystem;
using offroad::test::run;
using offroad::test::shell;
using offroad::test::shell_quoted;
using offroad::test::temp_dir;

TEST(FreshClone, DefaultTableOutputLeavesTheCheckoutClean) {
  const char* data = std::getenv("OFFROAD_DATA_DIR");
  const fs::path source = data ? fs::path(data) : fs::current_path();
  const auto head = shell("git -C " + shell_quoted(source) + " rev-parse --verify HEAD");
  if (head.code != 0)
    GTEST_SKIP() << source << " is not a git checkout (or git is not installed), so there is nothing to clone: "
                 << head.output;
  const std::string commit = head.output.substr(0, head.output.find('\n'));

  // the committed tree at HEAD (what a user clones); uncommitted edits of this tree are not in it
  const fs::path clone = temp_dir("fresh_clone") / "offroad-bench";
  const auto cloned = shell("git clone -q --no-checkout " + shell_quoted(source) + " " + shell_quoted(clone) + " && git -C " +
                            shell_quoted(clone) + " checkout -q --detach " + commit);
  ASSERT_EQ(cloned.code, 0) << cloned.output;
  const auto before = shell("git -C " + shell_quoted(clone) + " status --porcelain");
  ASSERT_EQ(before.code, 0) << before.output;
  ASSERT_EQ(before.output, "") << "the clone is not clean before the run";

  // the quick profile, as the user would try it first, with one learned row (its checkpoint
  // trained into the output folder) and one without; the binary reads the clone's data
  const auto r = run("table --profile quick --rows pid,teacher --jobs 2",
                     "cd " + shell_quoted(clone) + " && OFFROAD_DATA_DIR=" + shell_quoted(clone));
  ASSERT_EQ(r.code, 0) << r.output;
  // the run wrote where the README says, so a clean status below is not a run that wrote nothing
  EXPECT_TRUE(fs::exists(clone / "out" / "table" / "table_custom.md")) << r.output;
  EXPECT_TRUE(fs::exists(clone / "out" / "table" / "baselines" / "teacher" / "seed0" / "policy.ckpt")) << r.output;

  const auto after = shell("git -C " + shell_quoted(clone) + " status --porcelain");
  ASSERT_EQ(after.code, 0) << after.output;
  EXPECT_EQ(after.output, "") << "a table run into the default folder changed the checkout";
  fs::remove_all(clone.parent_path());
}

}  // namespace
