// `offroad table --profile quick`: the whole pipeline in miniature - every learned row trained with
// the quick profile, then every row of the table evaluated on one route per suite - and a learned
// row with two seeds, its missing seed trained by --retrain and its cells aggregated across seeds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "../command.h"

namespace {

namespace fs = std::filesystem;
using offroad::test::run;
using offroad::test::temp_dir;

nlohmann::json read_json(const fs::path& file) {
  std::ifstream in(file);
  return nlohmann::json::parse(in);
}

size_t count(const std::string& text, const std::string& needle) {
  size_t n = 0;
  for (size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + 1)) ++n;
  return n;
}

TEST(TablePipeline, QuickProfileTrainsEveryLearnedRowThenTablesEveryRow) {
  const fs::path out = temp_dir("table_pipeline/quick");
  const auto r = run("table --profile quick --jobs 2 --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  const nlohmann::json table = read_json(out / "table.json");
  // one training per checkpoint folder and seed the rows read, the teacher first
  std::set<std::string> checkpoints;
  for (const auto& row : table["rows"])
    if (row.contains("method"))
      for (const auto& seed : row["seeds"])
        checkpoints.insert(row["folder"].get<std::string>() + "/seed" + std::to_string(seed.get<int>()));
  EXPECT_GE(checkpoints.size(), 9u);  // at least the nine methods
  const std::string first = "[train 1/" + std::to_string(checkpoints.size()) + "] teacher seed 0 (profile quick)";
  EXPECT_NE(r.output.find(first), std::string::npos) << r.output;
  EXPECT_EQ(count(r.output, " done in "), checkpoints.size()) << r.output;
  EXPECT_EQ(table["baselines"], (out / "baselines").string());
  const auto& rows = table["rows"];
  ASSERT_GE(rows.size(), 18u);  // the paper's Tables 1 and 2 and BC, and the ablations
  int learned = 0;
  for (const auto& row : rows) {
    EXPECT_FALSE(row.contains("error")) << row.dump();
    for (const char* suite : {"slopes", "obstacles", "hybrid"}) {
      ASSERT_TRUE(row["categories"].contains(suite)) << row.dump();
      EXPECT_EQ(row["categories"][suite]["episodes"], row.contains("seeds") ? row["seeds"].size() : 1u) << row.dump();
    }
    if (!row.contains("method")) continue;
    ++learned;
    const std::string folder = row["folder"];
    for (const auto& s : row["seeds"]) {
      const std::string seed = "seed" + std::to_string(s.get<int>());
      EXPECT_TRUE(fs::exists(out / "baselines" / folder / seed / "policy.ckpt")) << folder << " " << seed;
      EXPECT_TRUE(fs::exists(out / "baselines" / folder / seed / "train.log")) << folder << " " << seed;
      EXPECT_TRUE(fs::exists(out / "runs" / row["name"].get<std::string>() / seed / "hybrid" / "episodes.jsonl"));
    }
    EXPECT_EQ(row["categories"]["hybrid"]["seeds"]["count"], row["seeds"].size()) << row.dump();
    EXPECT_EQ(row["categories"]["hybrid"]["episodes"], row["seeds"].size()) << row.dump();
  }
  EXPECT_GE(learned, 11);  // nine learned rows and the two RL+MPPI rows with the teacher as prior
  EXPECT_TRUE(fs::exists(out / "learning_curves.png"));
  EXPECT_TRUE(fs::exists(out / "routes_hybrid.png"));

  // a second seed of one method: --retrain trains just that (the teacher is there), and the row's
  // cells pool both seeds' episodes, with each seed's mean and their mean and std. The new seed is
  // one the bundled rows do not list (so the first run did not train it).
  int extra = 0;
  for (const auto& row : rows)
    if (row.contains("folder") && row["folder"] == "dagger")
      for (const auto& seed : row["seeds"]) extra = std::max(extra, seed.get<int>() + 1);
  ASSERT_GT(extra, 0) << "no dagger row in the bundled rows";
  const std::string extra_seed = "seed" + std::to_string(extra);
  const fs::path two = temp_dir("table_pipeline/two_seeds");
  std::ofstream(two / "rows.json") << R"({"rows": [{"name": "dagger2", "label": "DAgger x2", "controller": "dagger",
                                         "method": "dagger", "seeds": [0, )" << extra << "]}]}";
  const auto r2 = run("table --rows-file " + (two / "rows.json").string() + " --rows dagger2 --routes 2 --retrain " +
                      "--profile quick --baselines " + (out / "baselines").string() + " --out " + (two / "out").string());
  ASSERT_EQ(r2.code, 0) << r2.output;
  EXPECT_NE(r2.output.find("[train 1/1] dagger seed " + std::to_string(extra)), std::string::npos) << r2.output;
  EXPECT_EQ(r2.output.find("teacher seed 0 (profile"), std::string::npos) << r2.output;
  const nlohmann::json t2 = read_json(two / "out" / "table_custom.json");
  const auto& cell = t2["rows"][0]["categories"]["slopes"];
  EXPECT_EQ(cell["episodes"], 4);  // 2 routes x 2 seeds
  const auto& sr = cell["seeds"]["success_rate"];
  ASSERT_EQ(sr["per_seed"].size(), 2u);
  const double a = sr["per_seed"][0], b = sr["per_seed"][1];
  EXPECT_DOUBLE_EQ(sr["mean"].get<double>(), (a + b) / 2);
  EXPECT_NEAR(sr["std"].get<double>(), std::abs(a - b) / std::sqrt(2.0), 1e-12);
  EXPECT_DOUBLE_EQ(cell["success_rate"]["mean"].get<double>(), (a + b) / 2);
  for (const std::string& seed : {std::string("seed0"), extra_seed})
    EXPECT_TRUE(fs::exists(two / "out" / "runs" / "dagger2" / seed / "slopes" / "episodes.jsonl")) << seed;
  std::ifstream md(two / "out" / "table_custom.md");
  std::stringstream text;
  text << md.rdbuf();
  EXPECT_NE(text.str().find("| DAgger x2 | 2 |"), std::string::npos) << text.str();
  std::ifstream csv(two / "out" / "table_custom.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_NE(header.find("sr_seed_std"), std::string::npos) << header;

  // and a third run with everything in place trains nothing
  const auto r3 = run("table --rows-file " + (two / "rows.json").string() + " --rows dagger2 --routes 1 --retrain " +
                      "--baselines " + (out / "baselines").string() + " --out " + (two / "again").string());
  ASSERT_EQ(r3.code, 0) << r3.output;
  EXPECT_EQ(r3.output.find("[train"), std::string::npos) << r3.output;
}

TEST(TablePipeline, BadRetrainAndProfileValuesAreNamed) {
  offroad::test::expect_input_error(run("table --rows pid --retrain some"), "--retrain");
  const auto r = run("table --rows pid --profile huge");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("--profile"), std::string::npos) << r.output;
}

}  // namespace
