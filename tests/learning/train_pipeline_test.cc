// The learned rows end to end through the command line, as CI runs them: train a teacher (quick
// profile), fill TADPO's teacher buffer from it and train the student, then evaluate the student
// as the `tadpo` controller from its checkpoint.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "../command.h"

#include "learning/learned_controllers.h"
#include "offroad/error.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;

using test::CommandResult;
using test::run;

int csv_rows(const fs::path& file) {
  std::ifstream in(file);
  int rows = 0;
  for (std::string line; std::getline(in, line);) rows += line.empty() ? 0 : 1;
  return rows - 1;
}

TEST(TrainPipeline, TeacherThenTadpoThenEvaluation) {
  const fs::path dir = test::temp_dir("train_pipeline");
  const fs::path teacher = dir / "teacher", student = dir / "tadpo", eval = dir / "eval";

  const CommandResult t = run("train teacher --profile quick --seed 3 --out " + teacher.string());
  ASSERT_EQ(t.code, 0) << t.output;
  EXPECT_NE(t.output.find("steps/s"), std::string::npos) << t.output;
  EXPECT_NE(t.output.find("ETA"), std::string::npos) << t.output;
  for (const char* f : {"policy.ckpt", "training.csv", "learning_curve.png", "run.json"})
    EXPECT_TRUE(fs::exists(teacher / f)) << f;
  EXPECT_EQ(csv_rows(teacher / "training.csv"), 3);

  const CommandResult s = run("train tadpo --profile quick --seed 3 --out " + student.string() + " --teacher " +
                              (teacher / "policy.ckpt").string());
  ASSERT_EQ(s.code, 0) << s.output;
  EXPECT_NE(s.output.find("teacher buffer: 128 steps"), std::string::npos) << s.output;
  ASSERT_TRUE(fs::exists(student / "policy.ckpt"));
  // the update mixed teacher minibatches in
  std::ifstream csv(student / "training.csv");
  std::string line;
  std::getline(csv, line);  // header; teacher_minibatches is the 16th column
  int teacher_minibatches = 0;
  while (std::getline(csv, line)) {
    std::stringstream cells(line);
    std::string cell;
    for (int k = 0; k < 16 && std::getline(cells, cell, ','); ++k) {}
    teacher_minibatches += std::stoi(cell);
  }
  EXPECT_GT(teacher_minibatches, 0);
  const nlohmann::json run_info = nlohmann::json::parse(std::ifstream(student / "run.json"));
  EXPECT_EQ(run_info["teacher_buffer_steps"], 128);
  EXPECT_EQ(run_info["method"], "tadpo");

  const std::string config = "'{\"checkpoint\": \"" + (student / "policy.ckpt").string() + "\"}'";
  const CommandResult e =
      run("eval --controller tadpo --suite hybrid --routes 1 --config " + config + " --out " + eval.string());
  ASSERT_EQ(e.code, 0) << e.output;
  std::ifstream episodes(eval / "episodes.jsonl");
  ASSERT_TRUE(std::getline(episodes, line));
  const nlohmann::json record = nlohmann::json::parse(line);
  EXPECT_EQ(record["controller"], "tadpo");
  EXPECT_GT(record["decisions"].get<int>(), 1) << "the student drove (no controller error at reset)";
  EXPECT_NE(record["outcome"], "controller_error") << record.dump();

  // the teacher checkpoint is not a student: the tadpo controller refuses it before any episode, naming the file
  const std::string wrong = "'{\"checkpoint\": \"" + (teacher / "policy.ckpt").string() + "\"}'";
  const CommandResult w = run("eval --controller tadpo --suite hybrid --routes 1 --config " + wrong + " --out " +
                              (dir / "wrong").string());
  // before any episode: exit 2, nothing written
  EXPECT_EQ(w.code, 2) << w.output;
  EXPECT_NE(w.output.find("offroad: error: controller \"tadpo\" cannot start: " + (teacher / "policy.ckpt").string()),
            std::string::npos)
      << w.output;
  EXPECT_NE(w.output.find("holds a teacher policy"), std::string::npos) << w.output;
  EXPECT_FALSE(fs::exists(dir / "wrong" / "episodes.jsonl"));
}

// The cells of column `key` of a training.csv, one per row.
std::vector<std::string> csv_column(const fs::path& file, const std::string& key) {
  std::ifstream in(file);
  std::string line, cell;
  std::getline(in, line);
  std::stringstream header(line);
  int index = -1;
  for (int k = 0; std::getline(header, cell, ','); ++k)
    if (cell == key) index = k;
  std::vector<std::string> out;
  if (index < 0) return out;
  while (std::getline(in, line)) {
    std::stringstream cells(line + ",");  // so that a trailing empty cell is read
    for (int k = 0; k <= index && std::getline(cells, cell, ','); ++k) {}
    out.push_back(cell);
  }
  return out;
}

TEST(TrainPipeline, ImitationBaselinesTrainAndDriveFromTheirCheckpoints) {
  const fs::path dir = test::temp_dir("train_pipeline_imitation");
  const fs::path teacher = dir / "teacher" / "policy.ckpt";
  const CommandResult t = run("train teacher --profile quick --seed 5 --out " + (dir / "teacher").string());
  ASSERT_EQ(t.code, 0) << t.output;

  struct Expect {
    const char* method;
    int rows;
    const char* filled;  // a loss column the method has
    const char* empty;   // one it has not
  };
  for (const Expect& m : {Expect{"ppo+bc", 2, "bc_loss", "tad_loss"}, Expect{"bc", 2, "bc_loss", "q_loss"},
                          Expect{"dagger", 2, "bc_loss", "tad_loss"}, Expect{"iql", 2, "q_loss", "bc_loss"}}) {
    SCOPED_TRACE(m.method);
    const fs::path out = dir / m.method;
    const CommandResult r = run(std::string("train ") + m.method + " --profile quick --seed 5 --out " + out.string() +
                                " --teacher " + teacher.string());
    ASSERT_EQ(r.code, 0) << r.output;
    for (const char* f : {"policy.ckpt", "training.csv", "learning_curve.png", "run.json"})
      EXPECT_TRUE(fs::exists(out / f)) << f;
    EXPECT_EQ(csv_rows(out / "training.csv"), m.rows);
    for (const std::string& cell : csv_column(out / "training.csv", m.filled)) EXPECT_FALSE(cell.empty()) << m.filled;
    for (const std::string& cell : csv_column(out / "training.csv", m.empty)) EXPECT_TRUE(cell.empty()) << m.empty;
    const nlohmann::json info = nlohmann::json::parse(std::ifstream(out / "run.json"));
    EXPECT_EQ(info["method"], m.method);
    EXPECT_EQ(info["teacher_checkpoint"], teacher.string());
    if (std::string(m.method) != "dagger") {
      EXPECT_EQ(info["teacher_buffer_steps"], 128) << "4 envs x 32 steps";
    }

    const std::string config = "'{\"checkpoint\": \"" + (out / "policy.ckpt").string() + "\"}'";
    const CommandResult e = run(std::string("eval --controller ") + m.method + " --suite hybrid --routes 1 --config " +
                                config + " --out " + (out / "eval").string());
    ASSERT_EQ(e.code, 0) << e.output;
    std::ifstream episodes(out / "eval" / "episodes.jsonl");
    std::string line;
    ASSERT_TRUE(std::getline(episodes, line));
    const nlohmann::json record = nlohmann::json::parse(line);
    EXPECT_EQ(record["controller"], m.method);
    EXPECT_GT(record["decisions"].get<int>(), 1) << "the student drove";
    EXPECT_NE(record["outcome"], "controller_error") << record.dump();
  }
}

TEST(TrainPipeline, BadInputNamesTheCulprit) {
  const CommandResult m = run("train nosuch --profile quick");
  test::expect_input_error(m, "nosuch");
  const CommandResult p = run("train teacher --profile huge");
  test::expect_input_error(p, "huge");
  const fs::path missing = fs::path(OFFROAD_TEST_TMP) / "no_such_teacher.ckpt";
  const CommandResult t = run("train tadpo --profile quick --teacher " + missing.string() + " --out " +
                              (fs::path(OFFROAD_TEST_TMP) / "tadpo_no_teacher").string());
  test::expect_input_error(t, "no_such_teacher.ckpt");
}

TEST(LearnedControllers, MissingCheckpointIsAnInputErrorNamingTheFile) {
  learning::LearnedController controller("tadpo", learning::PolicyRole::student);
  controller.mutable_parameters().configure({{"checkpoint", "/nonexistent/student.ckpt"}}, "test");
  Route route;
  route.reference_path = {{0, 0}, {10, 0}};
  route.goal = {10, 0};
  Terrain terrain;
  EpisodeContext context;
  context.route = &route;
  context.terrain = &terrain;
  try {
    controller.reset(context);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/student.ckpt"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace offroad
