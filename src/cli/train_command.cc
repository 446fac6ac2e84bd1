#include "cli/train_command.h"
#include "cli/numeric_options.h"

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <memory>

#include "learning/training_pipeline.h"
#include "offroad/error.h"

namespace offroad::cli {

void add_train_command(CLI::App& app) {
  // the methods and what each trains, from the table that runs them
  const auto& table = learning::training_method_table();
  size_t width = 0;
  for (const learning::TrainingMethod& method : table) width = std::max(width, method.name.size() + 2);
  std::string names, teacher_guided, fixed_inputs, listing;
  const auto append = [](std::string& list, const std::string& name) { list += (list.empty() ? "" : ", ") + name; };
  for (const learning::TrainingMethod& method : table) {
    append(names, method.name);
    if (method.learns_from_teacher) append(teacher_guided, method.name);
    if (method.fixed_student_inputs) append(fixed_inputs, method.name);
    listing += "\n  " + method.name + std::string(width - method.name.size(), ' ') + method.description;
  }
  auto* cmd = app.add_subcommand("train", "Train a learned controller (" + names + ") into baselines/");
  cmd->footer("Methods:" + listing);
  auto options = std::make_shared<learning::TrainOptions>();
  auto seed = std::make_shared<uint64_t>(0);
  auto out = std::make_shared<std::string>();
  auto teacher = std::make_shared<std::string>();
  cmd->add_option("method", options->method, names)->required();
  cmd->add_option("--profile", options->profile, "quick (seconds, for CI) or full (the benchmark's run)")->capture_default_str();
  add_seed_option(cmd, "--seed", *seed, "training seed S");
  cmd->add_option("--out", *out, "output folder (default baselines/<method>/seed<S>/)");
  cmd->add_flag("--overwrite", options->overwrite,
                "replace the training the output folder holds (without it, such a folder is refused, so the "
                "bundled baselines/ are never trained over by accident)");
  auto resume = std::make_shared<std::string>();
  std::string resumable;
  for (const learning::TrainingMethod& method : table)
    if (method.resumable) append(resumable, method.name);
  cmd->add_option("--resume", *resume,
                  resumable + ": continue the run in this folder from its last checkpoint (resume/state.ckpt) with "
                              "the options it was started with; the continued run equals an uninterrupted one");
  add_integer_option<long long>(cmd, "--total-steps", options->total_steps, 1, 1'000'000'000'000LL,
                                "the run's length in env steps (PPO and SAC methods; unset: the profile's); with "
                                "--resume, train the run further to N steps");
  add_integer_option<int>(cmd, "--checkpoint-every", options->checkpoint_every, 1, 1'000'000,
                          "iterations between checkpoints and resume states (unset: the profile's, or the resumed "
                          "run's)");
  add_integer_option<long long>(cmd, "--keep-every", options->keep_every, 0, 1'000'000'000'000LL,
                                "keep a copy of the checkpoint, DIR/checkpoints/policy-<steps>.ckpt, at the first "
                                "iteration past each multiple of N env steps (0: none; unset: 250000, or the resumed "
                                "run's)");
  cmd->add_option("--teacher", *teacher,
                  teacher_guided + ": teacher checkpoint (default baselines/teacher/seed0/policy.ckpt: every "
                                   "student seed learns from the one bundled teacher)");
  cmd->add_option("--teacher-base", options->teacher_base,
                  "teacher only: none (the policy's output is the action) or pid (a residual policy on the PID "
                  "tracker's action on the dense waypoints); default: the profile's");
  cmd->add_option("--student-base", options->student_base,
                  "student methods (not " + fixed_inputs +
                      "): none (the paper's student) or pid (a residual policy on the PID tracker's action on the "
                      "sparse waypoints, an ablation); default: none");
  cmd->add_option("--student-sensor", options->student_sensor,
                  "student methods (not " + fixed_inputs +
                      "): depth (the onboard camera, the paper's) or height_patch (the teacher's exact height map "
                      "instead, an ablation); default: depth");
  cmd->add_option("--student-guidance", options->student_guidance,
                  "student methods (not " + fixed_inputs +
                      "): sparse (the next two MPPI-s waypoints, the paper's) or dense (the teacher's MPPI-d points "
                      "instead, an ablation); default: sparse");
  cmd->callback([=] {
    if (!resume->empty())
      for (const char* flag : {"--profile", "--seed", "--out", "--teacher-base", "--student-base", "--student-sensor",
                               "--student-guidance"})
        if (cmd->count(flag) > 0)
          throw InputError(std::string("train: --resume continues the run with the options it was started with; ") +
                           flag + " cannot change them");
    options->resume = *resume;
    options->seed = *seed;
    options->out = *out;
    options->teacher = *teacher;
    const learning::TrainResult result = learning::run_training(*options, &std::cout);
    std::printf("%s: %lld env steps (+%lld teacher buffer) in %.1f s, final return %.3g, success %.2f\n",
                options->method.c_str(), result.env_steps, result.teacher_buffer_steps, result.seconds,
                result.last.episodic_return, result.last.success_rate);
  });
}

}  // namespace offroad::cli
