// The SAC rows end to end through the command line: a quick teacher, then `offroad train sac` and
// `offroad train sac+teacher` (quick profile), then each student evaluated on one route as its
// controller.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "../command.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;

using test::CommandResult;
using test::run;

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream in(line);
  for (std::string cell; std::getline(in, cell, ',');) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.push_back("");
  return cells;
}

// The CSV as rows of column name -> cell.
std::vector<std::map<std::string, std::string>> read_csv(const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  const std::vector<std::string> header = split(line);
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    const std::vector<std::string> cells = split(line);
    EXPECT_EQ(cells.size(), header.size()) << line;
    std::map<std::string, std::string> row;
    for (size_t k = 0; k < header.size() && k < cells.size(); ++k) row[header[k]] = cells[k];
    rows.push_back(row);
  }
  return rows;
}

void expect_drives(const std::string& controller, const fs::path& checkpoint, const fs::path& out) {
  const std::string config = "'{\"checkpoint\": \"" + checkpoint.string() + "\"}'";
  const CommandResult e =
      run("eval --controller " + controller + " --suite hybrid --routes 1 --config " + config + " --out " + out.string());
  ASSERT_EQ(e.code, 0) << e.output;
  std::ifstream episodes(out / "episodes.jsonl");
  std::string line;
  ASSERT_TRUE(std::getline(episodes, line)) << e.output;
  const nlohmann::json record = nlohmann::json::parse(line);
  EXPECT_EQ(record["controller"], controller);
  EXPECT_GT(record["decisions"].get<int>(), 1) << "the student drove (no controller error at reset)";
  EXPECT_NE(record["outcome"], "controller_error") << record.dump();
}

TEST(SacPipeline, QuickSacAndSacTeacherTrainAndDrive) {
  const fs::path dir = test::temp_dir("sac_pipeline");
  const fs::path teacher = dir / "teacher", sac = dir / "sac", sac_teacher = dir / "sac_teacher";
  const CommandResult t = run("train teacher --profile quick --seed 4 --out " + teacher.string());
  ASSERT_EQ(t.code, 0) << t.output;

  const CommandResult s = run("train sac --profile quick --seed 4 --out " + sac.string());
  ASSERT_EQ(s.code, 0) << s.output;
  EXPECT_NE(s.output.find("steps/s"), std::string::npos) << s.output;
  EXPECT_NE(s.output.find("0 frozen teacher transitions"), std::string::npos) << s.output;
  for (const char* f : {"policy.ckpt", "training.csv", "learning_curve.png", "run.json"})
    EXPECT_TRUE(fs::exists(sac / f)) << f;
  const auto sac_rows = read_csv(sac / "training.csv");
  ASSERT_EQ(sac_rows.size(), 2u);
  EXPECT_FALSE(sac_rows.back().at("q_loss").empty()) << "updates ran in the second iteration";
  EXPECT_FALSE(sac_rows.back().at("alpha").empty());
  EXPECT_TRUE(sac_rows.back().at("teacher_sample_fraction").empty()) << "no teacher data in plain sac";
  EXPECT_EQ(std::stoi(sac_rows.back().at("env_steps")), 256);
  const nlohmann::json sac_run = nlohmann::json::parse(std::ifstream(sac / "run.json"));
  EXPECT_EQ(sac_run["method"], "sac");
  EXPECT_EQ(sac_run["env_steps"], 256);
  EXPECT_EQ(sac_run["updates"], (256 - 64) / 4 + 1);  // one per VecEnv step from the 64th env step on

  const CommandResult st = run("train sac+teacher --profile quick --seed 4 --out " + sac_teacher.string() +
                               " --teacher " + (teacher / "policy.ckpt").string());
  ASSERT_EQ(st.code, 0) << st.output;
  EXPECT_NE(st.output.find("teacher buffer: 128 steps"), std::string::npos) << st.output;
  EXPECT_NE(st.output.find("128 frozen teacher transitions"), std::string::npos) << st.output;
  const auto teacher_rows = read_csv(sac_teacher / "training.csv");
  ASSERT_EQ(teacher_rows.size(), 2u);
  const double share = std::stod(teacher_rows.back().at("teacher_sample_fraction"));
  EXPECT_GT(share, 0.3);
  EXPECT_LT(share, 0.9);
  const nlohmann::json teacher_run = nlohmann::json::parse(std::ifstream(sac_teacher / "run.json"));
  EXPECT_EQ(teacher_run["teacher_buffer_steps"], 128);

  expect_drives("sac", sac / "policy.ckpt", dir / "eval_sac");
  expect_drives("sac+teacher", sac_teacher / "policy.ckpt", dir / "eval_sac_teacher");

  // every method's checkpoint is one format, but the teacher's is no student: the controller refuses
  // it before any episode (exit 2, nothing written), naming the file
  const std::string wrong = "'{\"checkpoint\": \"" + (teacher / "policy.ckpt").string() + "\"}'";
  const CommandResult w = run("eval --controller sac --suite hybrid --routes 1 --config " + wrong + " --out " +
                              (dir / "wrong").string());
  test::expect_input_error(w, "controller \"sac\" cannot start: " + (teacher / "policy.ckpt").string() +
                                  ": holds a teacher policy, but a student is needed");
  EXPECT_FALSE(fs::exists(dir / "wrong" / "episodes.jsonl"));
}

TEST(SacPipeline, SacTeacherWithoutATeacherNamesTheFile) {
  const fs::path missing = fs::path(OFFROAD_TEST_TMP) / "no_such_sac_teacher.ckpt";
  const CommandResult t = run("train sac+teacher --profile quick --teacher " + missing.string() + " --out " +
                              (fs::path(OFFROAD_TEST_TMP) / "sac_no_teacher").string());
  test::expect_input_error(t, "no_such_sac_teacher.ckpt");
}

}  // namespace
}  // namespace offroad
