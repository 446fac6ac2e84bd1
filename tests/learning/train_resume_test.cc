// Training runs that resume (docs/learning.md, "Resuming a training run"): a quick-profile run
// killed with SIGKILL after an iteration (OFFROAD_TRAIN_KILL_AFTER_ITERATION) and resumed with
// --resume equals the uninterrupted run bit for bit - policy.ckpt's tensors and normaliser, and
// training.csv's rows but the timing columns; --total-steps extends a run by the documented rule;
// bad resumes are refused naming the file with nothing lost; the full-profile TADPO state fits 50 MB.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "../command.h"
#include "../temp_dir.h"

#include "core/paths.h"
#include "learning/policy_checkpoint.h"
#include "learning/training_options.h"
#include "rl/training_state.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;

using test::CommandResult;
using test::run;

// training.csv as rows of cells, the timing columns (steps_per_second, wall_time_s) blanked
std::vector<std::vector<std::string>> csv_without_timing(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::vector<std::string>> rows;
  std::vector<int> timing;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(cell);
    if (rows.empty())
      for (size_t k = 0; k < cells.size(); ++k)
        if (cells[k] == "steps_per_second" || cells[k] == "wall_time_s") timing.push_back(static_cast<int>(k));
    for (int k : timing)
      if (k < static_cast<int>(cells.size())) cells[k] = "";
    rows.push_back(cells);
  }
  return rows;
}

int column(const std::vector<std::vector<std::string>>& csv, const std::string& name) {
  for (size_t k = 0; k < csv.at(0).size(); ++k)
    if (csv[0][k] == name) return static_cast<int>(k);
  ADD_FAILURE() << "no column " << name;
  return 0;
}

learning::PolicyRole role_of(const std::string& method) {
  return method == "teacher" ? learning::PolicyRole::teacher : learning::PolicyRole::student;
}

// The two checkpoints' policies are the same bit for bit: every tensor and the normaliser.
void expect_same_policy(const fs::path& a, const fs::path& b, learning::PolicyRole role) {
  const learning::DrivingPolicy pa = learning::load_driving_policy(a, role);
  const learning::DrivingPolicy pb = learning::load_driving_policy(b, role);
  EXPECT_EQ(pa.metadata.steps, pb.metadata.steps);
  const auto params_a = pa.network->parameters(), params_b = pb.network->parameters();
  ASSERT_EQ(params_a.size(), params_b.size());
  for (size_t k = 0; k < params_a.size(); ++k) {
    EXPECT_EQ(params_a[k].name, params_b[k].name);
    EXPECT_TRUE(params_a[k].parameter->value == params_b[k].parameter->value) << params_a[k].name << " differs";
  }
  const nlohmann::json na = nn::CheckpointReader(a).metadata().extra, nb = nn::CheckpointReader(b).metadata().extra;
  EXPECT_EQ(na, nb);
  EXPECT_EQ(pa.actor_critic().normalizer().to_json(), pb.actor_critic().normalizer().to_json());
}

std::string options_of(const std::string& method, long long total_steps, const fs::path& out) {
  return "train " + method + " --profile quick --seed 5 --total-steps " + std::to_string(total_steps) +
         " --checkpoint-every 2 --out " + out.string();
}

class ResumeEqualsUninterrupted : public testing::TestWithParam<std::string> {};

// 4 iterations checkpointed every 2; killed after the 3rd, so the resume drops its training.csv
// row and replays the envs from the 2nd iteration's checkpoint.
TEST_P(ResumeEqualsUninterrupted, KilledAfterAnIterationThenResumed) {
  const std::string method = GetParam();
  const long long per_iteration = method == "teacher" ? 4 * 64 : 4 * 32;
  const long long total = 4 * per_iteration;
  const fs::path dir = test::temp_dir("train_resume/" + (method == "ppo+bc" ? std::string("ppo_bc") : method));
  const fs::path whole = dir / "whole", killed = dir / "killed";

  const CommandResult w = run(options_of(method, total, whole));
  ASSERT_EQ(w.code, 0) << w.output;

  const CommandResult k = run(options_of(method, total, killed), "OFFROAD_TRAIN_KILL_AFTER_ITERATION=3");
  ASSERT_NE(k.code, 0) << k.output;
  EXPECT_EQ(csv_without_timing(killed / "training.csv").size(), 4u) << "the header and 3 rows";
  EXPECT_FALSE(fs::exists(killed / "run.json"));
  const rl::TrainingState state = rl::TrainingState::load(killed / "resume" / "state.ckpt");
  EXPECT_EQ(state.value("run")["iteration"].integer(), 2);

  // a new run is never started over it
  const CommandResult again = run(options_of(method, total, killed));
  test::expect_input_error(again, "--resume " + killed.string());

  const CommandResult r = run("train " + method + " --resume " + killed.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("at iteration 2"), std::string::npos) << r.output;

  expect_same_policy(whole / "policy.ckpt", killed / "policy.ckpt", role_of(method));
  const auto a = csv_without_timing(whole / "training.csv"), b = csv_without_timing(killed / "training.csv");
  EXPECT_EQ(a.size(), 5u);
  EXPECT_EQ(a, b);

  const nlohmann::json info = nlohmann::json::parse(std::ifstream(killed / "run.json"));
  ASSERT_EQ(info["segments"].size(), 2u) << info.dump(2);
  EXPECT_EQ(info["segments"][0]["env_steps_start"], 0);
  EXPECT_EQ(info["segments"][0]["env_steps_end"], 2 * per_iteration);
  EXPECT_EQ(info["segments"][1]["env_steps_start"], 2 * per_iteration);
  EXPECT_EQ(info["segments"][1]["env_steps_end"], total);
  for (const char* key : {"hostname", "cpu_model", "revision", "started", "ended"})
    EXPECT_TRUE(info["segments"][1][key].is_string()) << key;
  EXPECT_EQ(info["env_steps"], total);
}

INSTANTIATE_TEST_SUITE_P(PpoFamily, ResumeEqualsUninterrupted, testing::Values("ppo", "tadpo", "teacher", "ppo+bc"),
                         [](const testing::TestParamInfo<std::string>& info) {
                           return info.param == "ppo+bc" ? std::string("ppo_bc") : info.param;
                         });

// --total-steps on a finished run trains it further: its rows so far stay, and from the current
// iteration i on the annealed learning rate is lr * (1 - i / the new iteration count).
TEST(TrainResume, TotalStepsExtendsAFinishedRun) {
  const fs::path dir = test::temp_dir("train_resume/extend");
  const fs::path run_dir = dir / "ppo";
  const long long per_iteration = 4 * 32;
  ASSERT_EQ(run("train ppo --profile quick --seed 2 --total-steps " + std::to_string(2 * per_iteration) + " --out " +
                run_dir.string())
                .code,
            0);
  const auto before = csv_without_timing(run_dir / "training.csv");
  ASSERT_EQ(before.size(), 3u);

  // complete: nothing to resume without a longer total; below what is done: refused
  test::expect_input_error(run("train ppo --resume " + run_dir.string()), "is complete at 256 env steps");
  test::expect_input_error(run("train ppo --resume " + run_dir.string() + " --total-steps 128"),
                           "--total-steps 128 is below the 256 env steps");

  const CommandResult r = run("train ppo --resume " + run_dir.string() + " --total-steps " + std::to_string(5 * per_iteration));
  ASSERT_EQ(r.code, 0) << r.output;
  const auto after = csv_without_timing(run_dir / "training.csv");
  ASSERT_EQ(after.size(), 6u);
  EXPECT_EQ(after[1], before[1]);
  EXPECT_EQ(after[2], before[2]);
  const int lr = column(after, "learning_rate");
  const double base = learning::train_profile("quick").student_ppo.learning_rate;
  const double expected[] = {base, base * 0.5, base * (1 - 2.0 / 5), base * (1 - 3.0 / 5), base * (1 - 4.0 / 5)};
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(std::stod(after[i + 1][lr]), expected[i], 1e-5 * base) << "iteration " << i;
  const nlohmann::json info = nlohmann::json::parse(std::ifstream(run_dir / "run.json"));
  EXPECT_EQ(info["env_steps"], 5 * per_iteration);
  EXPECT_EQ(info["segments"].size(), 2u);
  EXPECT_EQ(info["profile"]["student_ppo"]["total_steps"], 5 * per_iteration);
}

// The files of a folder, byte for byte (to check that a refused resume wrote nothing).
std::map<std::string, std::string> contents(const fs::path& folder) {
  std::map<std::string, std::string> out;
  for (const auto& entry : fs::recursive_directory_iterator(folder))
    if (entry.is_regular_file()) out[fs::relative(entry.path(), folder).string()] = read_file(entry.path());
  return out;
}

TEST(TrainResume, BadResumesAreRefusedNamingTheFileAndNothingIsLost) {
  const fs::path dir = test::temp_dir("train_resume/bad");
  const fs::path ppo = dir / "ppo", empty = dir / "empty";
  ASSERT_NE(run("train ppo --profile quick --seed 4 --out " + ppo.string(), "OFFROAD_TRAIN_KILL_AFTER_ITERATION=1").code, 0);
  const fs::path state = ppo / "resume" / "state.ckpt";
  ASSERT_TRUE(fs::exists(state));
  const auto kept = contents(ppo);

  // no run, no folder
  fs::create_directories(empty);
  test::expect_input_error(run("train ppo --resume " + empty.string()), (empty / "resume" / "state.ckpt").string());
  test::expect_input_error(run("train ppo --resume " + (dir / "missing").string()), "no such run folder");
  // a run of another method
  test::expect_input_error(run("train tadpo --resume " + ppo.string()), "a training of ppo, not tadpo");
  // a method that does not resume yet
  test::expect_input_error(run("train bc --resume " + ppo.string()), "bc runs cannot be resumed yet");
  // options the run fixed
  test::expect_input_error(run("train ppo --resume " + ppo.string() + " --seed 3"), "--seed cannot change them");
  EXPECT_EQ(contents(ppo), kept);

  // truncated, then corrupted (one byte of the payload flipped)
  const std::string bytes = read_file(state);
  write_file_atomic(state, bytes.substr(0, bytes.size() / 2));
  test::expect_input_error(run("train ppo --resume " + ppo.string()), state.string() + ": truncated");
  std::string flipped = bytes;
  flipped[flipped.size() - 3] ^= 0x40;
  write_file_atomic(state, flipped);
  test::expect_input_error(run("train ppo --resume " + ppo.string()), state.string() + ": corrupted");
  auto now = contents(ppo);
  now.erase("resume/state.ckpt");
  auto before = kept;
  before.erase("resume/state.ckpt");
  EXPECT_EQ(now, before);

  // restored, it resumes
  write_file_atomic(state, bytes);
  const CommandResult r = run("train ppo --resume " + ppo.string());
  EXPECT_EQ(r.code, 0) << r.output;
}

// The resume state of a full-profile TADPO run, computed from its parts' sizes: the student
// network and normaliser, Adam's two double moments, the log of every iteration and the eight envs'
// actions over the longest episode a full-profile route allows - serialised for real.
TEST(TrainResume, FullProfileTadpoStateFitsInFiftyMegabytes) {
  const learning::TrainProfile profile = learning::train_profile("full");
  // the student's inputs are the bundled teacher's
  const learning::DrivingPolicy teacher =
      learning::load_driving_policy(learning::default_checkpoint("teacher"), learning::PolicyRole::teacher);
  const rl::ObservationLayout layout = learning::student_layout(teacher.inputs);
  rl::ActorCritic policy(layout, 2, profile.student_network, 1);
  nn::Adam adam(policy.parameters());

  rl::TrainingState state;
  policy.save_to(state.networks(), "policy");
  rl::save_adam(state, "ppo.adam", adam);
  const long long per_iteration = static_cast<long long>(profile.student_ppo.steps_per_env) * profile.num_envs;
  const long long iterations = profile.student_ppo.total_steps / per_iteration;
  nlohmann::json log = nlohmann::json::array();
  for (long long i = 0; i < iterations; ++i) log.push_back(rl::to_json(rl::blank_iteration_stats()));
  state.values()["log"] = log;
  // the longest episode: a random route of the full profile's longest length, or a train-suite route
  const RouteOptions& routes = profile.routes.random_options;
  const double longest_s = std::max(routes.time_base_s + routes.max_length_m / routes.time_speed_mps, 140.0);
  const int steps = static_cast<int>(std::ceil(longest_s / profile.env.world.control_dt)) + 1;
  std::vector<rl::EnvReplay> replay(profile.num_envs);
  for (rl::EnvReplay& r : replay) {
    r.length = steps;
    r.actions.assign(2 * steps, 0.25f);
  }
  rl::save_env_replay(state, "ppo.envs", replay);
  const size_t bytes = state.serialize().size();
  const size_t parameters = [&] {
    size_t n = 0;
    for (const nn::NamedParameter& p : policy.parameters()) n += p.parameter->value.size();
    return n;
  }();
  EXPECT_GT(bytes, 20 * parameters) << "the floats and the two double moments are all in";
  EXPECT_LE(bytes, 50u * 1000 * 1000) << parameters << " parameters";
  std::cout << "full-profile TADPO resume state: " << bytes << " bytes (" << parameters << " parameters, " << steps
            << " replay steps per env)" << std::endl;
}

}  // namespace
}  // namespace offroad
