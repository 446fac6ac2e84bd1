// Training runs that resume (docs/learning.md, "Resuming a training run"): a quick-profile run
// killed with SIGKILL after an iteration (OFFROAD_TRAIN_KILL_AFTER_ITERATION) and resumed with
// --resume equals the uninterrupted run bit for bit - policy.ckpt's tensors and normaliser (SAC's
// critics too), and training.csv's rows but the timing columns - for every method; --total-steps
// extends a run by the documented rule; bad resumes are refused naming the file with nothing lost;
// a state whose regenerated data differs is refused; every method's full-profile state fits 50 MB.
#include <gtest/gtest.h>

#include <cctype>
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
#include "core/random.h"
#include "learning/policy_checkpoint.h"
#include "learning/training_options.h"
#include "rl/bc.h"
#include "rl/iql.h"
#include "rl/sac.h"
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
  const nn::CheckpointReader ra(a), rb(b);
  EXPECT_EQ(ra.metadata().extra, rb.metadata().extra);
  const auto* sac_a = dynamic_cast<const rl::SacActor*>(pa.network.get());
  const auto* sac_b = dynamic_cast<const rl::SacActor*>(pb.network.get());
  if (!sac_a) {
    EXPECT_EQ(pa.actor_critic().normalizer().to_json(), pb.actor_critic().normalizer().to_json());
    return;
  }
  ASSERT_TRUE(sac_b);
  EXPECT_EQ(sac_a->normalizer().to_json(), sac_b->normalizer().to_json());
  // SAC's training state beside the policy: the critic and its target
  for (const char* module : {"critic", "target_critic"}) {
    rl::SacCritic ca(sac_a->layout(), sac_a->action_size(), sac_a->config(), 1);
    rl::SacCritic cb(sac_a->layout(), sac_a->action_size(), sac_a->config(), 2);
    ra.load_module(module, ca);
    rb.load_module(module, cb);
    const auto qa = ca.parameters(), qb = cb.parameters();
    ASSERT_EQ(qa.size(), qb.size());
    for (size_t k = 0; k < qa.size(); ++k)
      EXPECT_TRUE(qa[k].parameter->value == qb[k].parameter->value) << module << " " << qa[k].name << " differs";
  }
}

// A method's resume test: the run's iterations, its checkpoint interval and the iteration after
// which it is killed. Methods whose length is env steps (PPO, SAC) run 4 iterations checkpointed
// every 2 and are killed after the 3rd, so the resume drops a training.csv row; bc, iql and dagger
// have the quick profile's 2 iterations (their length is epochs or gradient steps), checkpointed
// every one and killed after the 1st.
struct ResumeCase {
  std::string method;
  long long per_iteration = 0;  ///< env steps per iteration (0: not counted in env steps)
  int iterations = 0, checkpoint_every = 0, kill_after = 0;
  int resumed_at() const { return kill_after / checkpoint_every * checkpoint_every; }
};

ResumeCase resume_case(const std::string& method) {
  if (method == "bc" || method == "iql" || method == "dagger") return {method, method == "dagger" ? 4 * 32 : 0, 2, 1, 1};
  return {method, method == "teacher" ? 4 * 64 : 4 * 32, 4, 2, 3};
}

std::string options_of(const ResumeCase& c, const fs::path& out) {
  // env-step methods also keep a checkpoint at the 3rd iteration's steps, between two checkpoints
  const std::string length =
      c.method == "bc" || c.method == "iql" || c.method == "dagger"
          ? ""
          : " --total-steps " + std::to_string(c.iterations * c.per_iteration) + " --keep-every " +
                std::to_string(3 * c.per_iteration);
  return "train " + c.method + " --profile quick --seed 5" + length + " --checkpoint-every " +
         std::to_string(c.checkpoint_every) + " --out " + out.string();
}

std::string folder_name(const std::string& method) {
  std::string name = method;
  for (char& ch : name)
    if (ch == '+') ch = '_';
  return name;
}

class ResumeEqualsUninterrupted : public testing::TestWithParam<std::string> {};

// The run killed after an iteration resumes from its last checkpoint (replaying its envs,
// regenerating its data) and ends equal to the uninterrupted one.
TEST_P(ResumeEqualsUninterrupted, KilledAfterAnIterationThenResumed) {
  const ResumeCase c = resume_case(GetParam());
  const std::string& method = c.method;
  const fs::path dir = test::temp_dir("train_resume/" + folder_name(method));
  const fs::path whole = dir / "whole", killed = dir / "killed";

  const CommandResult w = run(options_of(c, whole));
  ASSERT_EQ(w.code, 0) << w.output;

  const CommandResult k =
      run(options_of(c, killed), "OFFROAD_TRAIN_KILL_AFTER_ITERATION=" + std::to_string(c.kill_after));
  ASSERT_NE(k.code, 0) << k.output;
  EXPECT_EQ(csv_without_timing(killed / "training.csv").size(), c.kill_after + 1u) << "the header and the rows";
  EXPECT_FALSE(fs::exists(killed / "run.json"));
  const rl::TrainingState state = rl::TrainingState::load(killed / "resume" / "state.ckpt");
  EXPECT_EQ(state.value("run")["iteration"].integer(), c.resumed_at());

  // a new run is never started over it
  const CommandResult again = run(options_of(c, killed));
  test::expect_input_error(again, "--resume " + killed.string());

  const CommandResult r = run("train " + method + " --resume " + killed.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("at iteration " + std::to_string(c.resumed_at())), std::string::npos) << r.output;

  expect_same_policy(whole / "policy.ckpt", killed / "policy.ckpt", role_of(method));
  // the kept checkpoints: the same files, the same policies (the one at the killed iteration
  // written again by the resumed run)
  const auto kept_whole = learning::kept_checkpoints(whole), kept_killed = learning::kept_checkpoints(killed);
  ASSERT_EQ(kept_whole.size(), kept_killed.size());
  for (size_t k = 0; k < kept_whole.size(); ++k) {
    EXPECT_EQ(kept_whole[k].first, kept_killed[k].first);
    expect_same_policy(kept_whole[k].second, kept_killed[k].second, role_of(method));
    EXPECT_EQ(learning::load_driving_policy(kept_whole[k].second, role_of(method)).metadata.steps, kept_whole[k].first);
  }
  if (c.per_iteration > 0 && method != "dagger") {
    ASSERT_EQ(kept_whole.size(), 1u) << "one multiple of 3 iterations' steps in 4 iterations";
    EXPECT_EQ(kept_whole[0].first, 3 * c.per_iteration);
  } else {
    EXPECT_TRUE(kept_whole.empty()) << "no multiple of 250 000 env steps in a quick run";
  }
  const auto a = csv_without_timing(whole / "training.csv"), b = csv_without_timing(killed / "training.csv");
  EXPECT_EQ(a.size(), c.iterations + 1u);
  EXPECT_EQ(a, b);

  const nlohmann::json info = nlohmann::json::parse(std::ifstream(killed / "run.json"));
  ASSERT_EQ(info["segments"].size(), 2u) << info.dump(2);
  for (const char* key : {"hostname", "cpu_model", "revision", "started", "ended"})
    EXPECT_TRUE(info["segments"][1][key].is_string()) << key;
  // a completed run has nothing to continue
  test::expect_input_error(run("train " + method + " --resume " + killed.string()), "is complete");
  if (c.per_iteration == 0) return;  // bc, iql: env_steps is no run length
  const long long per_iteration = c.per_iteration, total = c.iterations * c.per_iteration;
  EXPECT_EQ(info["segments"][0]["env_steps_start"], 0);
  EXPECT_EQ(info["segments"][0]["env_steps_end"], c.resumed_at() * per_iteration);
  EXPECT_EQ(info["segments"][1]["env_steps_start"], c.resumed_at() * per_iteration);
  EXPECT_EQ(info["segments"][1]["env_steps_end"], total);
  EXPECT_EQ(info["env_steps"], total);
}

const auto kParamName = [](const testing::TestParamInfo<std::string>& info) { return folder_name(info.param); };
INSTANTIATE_TEST_SUITE_P(PpoFamily, ResumeEqualsUninterrupted, testing::Values("ppo", "tadpo", "teacher", "ppo+bc"),
                         kParamName);
INSTANTIATE_TEST_SUITE_P(Imitation, ResumeEqualsUninterrupted, testing::Values("bc", "iql", "dagger"), kParamName);
INSTANTIATE_TEST_SUITE_P(Sac, ResumeEqualsUninterrupted, testing::Values("sac", "sac+teacher"), kParamName);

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
  // a run of another method that learns otherwise
  test::expect_input_error(run("train bc --resume " + ppo.string()), "a training of ppo, not bc");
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

// The steps of the longest episode a full-profile route allows: a random route of the profile's
// longest length, or a train-suite route.
int longest_episode_steps(const learning::TrainProfile& profile) {
  const RouteOptions& routes = profile.routes.random_options;
  const double longest_s = std::max(routes.time_base_s + routes.max_length_m / routes.time_speed_mps, 140.0);
  return static_cast<int>(std::ceil(longest_s / profile.env.world.control_dt)) + 1;
}

// `envs` envs each midway through the longest episode, as the resume state records them.
std::vector<rl::EnvReplay> longest_replay(const learning::TrainProfile& profile) {
  const int steps = longest_episode_steps(profile);
  std::vector<rl::EnvReplay> replay(profile.num_envs);
  for (rl::EnvReplay& r : replay) {
    r.length = steps;
    r.actions.assign(2 * steps, 0.25f);
  }
  return replay;
}

void add_log(rl::TrainingState& state, long long iterations) {
  nlohmann::json log = nlohmann::json::array();
  for (long long i = 0; i < iterations; ++i) log.push_back(rl::to_json(rl::blank_iteration_stats()));
  state.values()["log"] = log;
}

size_t parameter_count(const std::vector<nn::NamedParameter>& parameters) {
  size_t n = 0;
  for (const nn::NamedParameter& p : parameters) n += p.parameter->value.size();
  return n;
}

// The bundled teacher's inputs: what every student of the full profile observes.
learning::DrivingObservationConfig bundled_inputs() {
  return learning::load_driving_policy(learning::default_checkpoint("teacher"), learning::PolicyRole::teacher).inputs;
}

// A full-profile student's network and normaliser, its Adam (`adam`) and a log of `iterations`.
rl::TrainingState student_state(const learning::TrainProfile& profile, const std::string& adam, long long iterations,
                                size_t& parameters) {
  rl::ActorCritic policy(learning::student_layout(bundled_inputs()), 2, profile.student_network, 1);
  nn::Adam optimizer(policy.parameters());
  rl::TrainingState state;
  policy.save_to(state.networks(), "policy");
  rl::save_adam(state, adam, optimizer);
  add_log(state, iterations);
  parameters = parameter_count(policy.parameters());
  return state;
}

// The resume state of a full-profile TADPO run, computed from its parts' sizes: the student
// network and normaliser, Adam's two double moments, the log of every iteration and the eight envs'
// actions over the longest episode a full-profile route allows - serialised for real.
TEST(TrainResume, FullProfileTadpoStateFitsInFiftyMegabytes) {
  const learning::TrainProfile profile = learning::train_profile("full");
  const long long per_iteration = static_cast<long long>(profile.student_ppo.steps_per_env) * profile.num_envs;
  size_t parameters = 0;
  rl::TrainingState state = student_state(profile, "ppo.adam", profile.student_ppo.total_steps / per_iteration, parameters);
  rl::save_env_replay(state, "ppo.envs", longest_replay(profile));
  const size_t bytes = state.serialize().size();
  EXPECT_GT(bytes, 20 * parameters) << "the floats and the two double moments are all in";
  EXPECT_LE(bytes, 50u * 1000 * 1000) << parameters << " parameters";
  std::cout << "full-profile TADPO resume state: " << bytes << " bytes (" << parameters << " parameters, "
            << longest_episode_steps(profile) << " replay steps per env)" << std::endl;
}

// bc and iql: the learners' own save_state() on a one-sample stand-in for the teacher buffer (the
// buffer is regenerated, never stored, so its size does not matter), the evaluation envs midway
// through the longest episode and the log of every iteration.
TEST(TrainResume, FullProfileBcAndIqlStatesFitInFiftyMegabytes) {
  const learning::TrainProfile profile = learning::train_profile("full");
  const learning::DrivingObservationConfig inputs = bundled_inputs();
  const rl::ObservationLayout student = learning::student_layout(inputs);
  rl::ObservationLayout layout = student;  // the teacher buffer's: the teacher's input beside
  layout.privileged_size = learning::policy_layout(learning::PolicyRole::teacher, inputs).vector_size;
  rl::TeacherData data{rl::RolloutBuffer(1, 1, layout, 2), {}, rl::ObservationBatch::zeros(layout, 1), {}, {}};

  for (const std::string method : {"bc", "iql"}) {
    rl::ActorCritic policy(student, 2, profile.student_network, 1);
    rl::TrainingState state;
    size_t parameters = 0, optimised = 0;  // all the networks' / those with Adam moments
    if (method == "bc") {
      rl::BcTrainer trainer(policy, data.buffer.observations, data.buffer.actions, profile.bc);
      trainer.save_state(state);
      add_log(state, trainer.total_iterations());
      parameters = optimised = parameter_count(policy.parameters());
    } else {
      rl::IqlTrainer trainer(policy, data, profile.iql);
      trainer.save_state(state);
      add_log(state, trainer.total_iterations());
      optimised = parameter_count(policy.parameters()) + parameter_count(trainer.value_network().parameters()) +
                  2 * parameter_count(trainer.q_network(0).parameters());
      parameters = optimised + 2 * parameter_count(trainer.q_network(0).parameters());  // the targets
    }
    rl::save_env_replay(state, "evaluation.envs", longest_replay(profile));
    const size_t bytes = state.serialize().size();
    EXPECT_GT(bytes, 4 * parameters + 16 * optimised) << method << ": the floats and the double moments are all in";
    EXPECT_LE(bytes, 50u * 1000 * 1000) << method;
    std::cout << "full-profile " << method << " resume state: " << bytes << " bytes (" << parameters
              << " parameters)" << std::endl;
  }
}

// dagger, sac and sac+teacher: the networks, their Adams and every action the envs were stepped
// with over the whole run (float32; DAgger: iterations x steps_per_env x envs, SAC: total_steps).
TEST(TrainResume, FullProfileDaggerAndSacStatesFitInFiftyMegabytes) {
  const learning::TrainProfile profile = learning::train_profile("full");
  const rl::ObservationLayout layout = learning::student_layout(bundled_inputs());
  {
    size_t parameters = 0;
    rl::TrainingState state = student_state(profile, "dagger.adam", profile.dagger.iterations, parameters);
    const long long steps = static_cast<long long>(profile.dagger.iterations) * profile.dagger.steps_per_env * profile.num_envs;
    rl::save_floats(state, "dagger.actions", std::vector<float>(2 * steps, 0.25f));
    const size_t bytes = state.serialize().size();
    EXPECT_GT(bytes, 20 * parameters + 8 * steps) << "the network, its moments and the actions are all in";
    EXPECT_LE(bytes, 50u * 1000 * 1000);
    std::cout << "full-profile dagger resume state: " << bytes << " bytes (" << steps << " recorded env steps)" << std::endl;
  }
  {
    rl::SacAgent agent(layout, 2, profile.sac_network, profile.sac.initial_alpha, 1);
    nn::Adam actor(agent.actor.parameters()), critic(agent.critic.parameters()),
        alpha({nn::NamedParameter{"log_alpha", &agent.log_alpha}});
    rl::TrainingState state;
    agent.actor.save_to(state.networks(), "actor");
    state.networks().add_module("critic", agent.critic);
    state.networks().add_module("target_critic", agent.target_critic);
    rl::save_adam(state, "sac.actor_adam", actor);
    rl::save_adam(state, "sac.critic_adam", critic);
    rl::save_adam(state, "sac.alpha_adam", alpha);
    rl::save_floats(state, "sac.actions", std::vector<float>(2 * profile.sac.total_steps, 0.25f));
    add_log(state, profile.sac.total_steps / (static_cast<long long>(profile.sac.steps_per_env) * profile.num_envs));
    const size_t bytes = state.serialize().size();
    const size_t parameters = parameter_count(agent.actor.parameters()) + 2 * parameter_count(agent.critic.parameters());
    EXPECT_GT(bytes, 12 * parameters + 8 * profile.sac.total_steps) << "the networks, moments and actions are all in";
    EXPECT_LE(bytes, 50u * 1000 * 1000);
    std::cout << "full-profile sac / sac+teacher resume state: " << bytes << " bytes (" << parameters << " parameters, "
              << profile.sac.total_steps << " recorded env steps; the replay buffer would be "
              << profile.sac.replay_capacity * rl::ReplayBuffer::bytes_per_transition(layout, 2) << " bytes)" << std::endl;
  }
}

// A state whose data regenerated on resume does not hash as the run's (another build, other data -
// here the saved hash altered and the checksum made to match) is refused naming the file and the data.
class RegeneratedDataIsChecked : public testing::TestWithParam<std::string> {};

TEST_P(RegeneratedDataIsChecked, ADifferentHashIsRefusedNamingTheFile) {
  const ResumeCase c = resume_case(GetParam());
  const std::map<std::string, std::pair<std::string, std::string>> keys = {
      {"bc", {"\"teacher_buffer_hash\":", "the teacher buffer regenerated"}},
      {"dagger", {"\"aggregate_hash\":", "the DAgger aggregate regenerated"}},
      {"sac+teacher", {"\"replay_hash\":", "the replay buffer regenerated"}}};
  const auto& [key, message] = keys.at(c.method);
  const fs::path dir = test::temp_dir("train_resume/tampered_" + folder_name(c.method)) / "run";
  ASSERT_NE(run(options_of(c, dir), "OFFROAD_TRAIN_KILL_AFTER_ITERATION=" + std::to_string(c.checkpoint_every)).code, 0);
  const fs::path file = dir / "resume" / "state.ckpt";
  std::string bytes = read_file(file);
  const size_t at = bytes.find(key);
  ASSERT_NE(at, std::string::npos) << key;
  size_t last = at + key.size();
  while (std::isdigit(static_cast<unsigned char>(bytes[last + 1]))) ++last;
  bytes[last] = bytes[last] == '1' ? '2' : '1';  // the same length, another hash
  uint64_t checksum = hash_bytes(std::string_view(bytes).substr(32));
  for (int i = 0; i < 8; ++i) bytes[24 + i] = static_cast<char>((checksum >> (8 * i)) & 0xff);
  write_file_atomic(file, bytes);
  test::expect_input_error(run("train " + c.method + " --resume " + dir.string()), file.string() + ": " + message);
}

INSTANTIATE_TEST_SUITE_P(Methods, RegeneratedDataIsChecked, testing::Values("bc", "dagger", "sac+teacher"), kParamName);

}  // namespace
}  // namespace offroad
