// The TD-MPC rows end to end through the command line: `offroad train tdmpc` (quick profile), its
// run folder, `--resume` refused, and both controllers evaluated from the checkpoint on a short
// suite; a checkpoint of another method is refused by name.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "../command.h"
#include "../short_suite.h"
#include "../temp_dir.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;

using test::CommandResult;
using test::run;

// Each record of the eval: the controller drove (decided more than once, no controller error).
void expect_drives(const std::string& controller, const std::string& config, const fs::path& suite,
                   const fs::path& out) {
  const CommandResult e =
      run("eval --controller " + controller + " --suite " + suite.string() + " --config '" + config + "' --out " +
          out.string());
  ASSERT_EQ(e.code, 0) << e.output;
  std::ifstream episodes(out / "episodes.jsonl");
  int records = 0;
  for (std::string line; std::getline(episodes, line); ++records) {
    const nlohmann::json record = nlohmann::json::parse(line);
    EXPECT_EQ(record["controller"], controller);
    EXPECT_GT(record["decisions"].get<int>(), 1) << record.dump();
    EXPECT_NE(record["outcome"], "controller_error") << record.dump();
  }
  EXPECT_EQ(records, 2) << e.output;
}

TEST(TdmpcPipeline, QuickTdmpcTrainsAndBothControllersDrive) {
  const fs::path dir = test::temp_dir("tdmpc_pipeline");
  const fs::path out = dir / "tdmpc";
  const CommandResult t = run("train tdmpc --profile quick --seed 3 --out " + out.string());
  ASSERT_EQ(t.code, 0) << t.output;
  EXPECT_NE(t.output.find("steps/s"), std::string::npos) << t.output;
  EXPECT_NE(t.output.find("planner 2 iterations x 40 sequences of 3 steps"), std::string::npos) << t.output;
  for (const char* f : {"policy.ckpt", "training.csv", "learning_curve.png", "run.json"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const nlohmann::json record = nlohmann::json::parse(std::ifstream(out / "run.json"));
  EXPECT_EQ(record["method"], "tdmpc");
  EXPECT_EQ(record["env_steps"], 256);
  EXPECT_EQ(record["updates"], (256 - 64) / 4 + 1);  // one per VecEnv step from the 64th env step on
  EXPECT_GT(record["median_plan_seconds"].get<double>(), 0.0);
  EXPECT_EQ(record["tdmpc"]["planner"]["samples"], 32);

  // no resume state: --resume is refused naming the method
  test::expect_input_error(run("train tdmpc --resume " + out.string()), "tdmpc runs cannot be resumed yet");

  const fs::path suite = test::write_short_suite({"tdmpc-short", 2}, dir / "short.json");
  const std::string checkpoint = (out / "policy.ckpt").string();
  expect_drives("tdmpc", "{\"checkpoint\": \"" + checkpoint + "\"}", suite, dir / "eval_tdmpc");
  expect_drives("tdmpc-d+pid", "{\"checkpoint\": \"" + checkpoint + "\", \"iterations\": 1}", suite,
                dir / "eval_tdmpc_dpid");

  // bad planner settings are refused before any episode, naming the controller and the value
  const CommandResult bad = run("eval --controller tdmpc --suite " + suite.string() + " --config '{\"checkpoint\": \"" +
                                checkpoint + "\", \"elites\": 500}' --out " + (dir / "bad").string());
  test::expect_input_error(bad, "elites 500 must be in [1, samples + policy_samples]");
}

TEST(TdmpcPipeline, AnotherMethodsCheckpointIsRefusedByName) {
  const fs::path dir = test::temp_dir("tdmpc_wrong");
  const CommandResult s = run("train sac --profile quick --seed 1 --out " + (dir / "sac").string());
  ASSERT_EQ(s.code, 0) << s.output;
  const fs::path suite = test::write_short_suite({"tdmpc-wrong", 1}, dir / "short.json");
  const std::string sac = (dir / "sac" / "policy.ckpt").string();
  const CommandResult e = run("eval --controller tdmpc-d+pid --suite " + suite.string() + " --config '{\"checkpoint\": \"" +
                              sac + "\"}' --out " + (dir / "eval").string());
  test::expect_input_error(e, sac + ": holds no TD-MPC model");
  EXPECT_FALSE(fs::exists(dir / "eval" / "episodes.jsonl"));
}

}  // namespace
}  // namespace offroad
