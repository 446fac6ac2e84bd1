// `offroad train bc|dagger|iql`: the recipes of the learned baselines that learn from the frozen
// teacher without PPO's loop (run_training dispatches here; ppo+bc is PPO-shaped and lives in
// training_pipeline.cc).
//
//   bc      the teacher (baselines/teacher/seed0/policy.ckpt) drives with its privileged inputs
//           while the student's observations are recorded (offline_teacher_steps_per_env x envs
//           steps), then BC (bc.h) on that buffer
//   iql     the same buffer, then IQL (iql.h)
//   dagger  DAgger (dagger.h): the teacher / student mixture drives the student env (with the
//           privileged part for the teacher), the teacher labels, the student is retrained
//
// bc and iql never act while they learn, so after each logged iteration the deterministic student
// drives the student envs for evaluation_steps_per_env steps (not training data): the return and
// success rate of training.csv and the learning curve (plotted against gradient steps) are of
// those evaluation episodes, over the last 100; `episodes` counts them, `steps_per_second` is the
// evaluation's, `env_steps` the teacher buffer's size. dagger logs its own rollouts (the mixture's
// episodes) against env steps (= the aggregate's size).
#pragma once

#include <ostream>

#include "learning/training_options.h"

namespace offroad::learning {

/// Runs `options.method` ("bc", "dagger" or "iql") with `profile`; writes policy.ckpt,
/// training.csv, learning_curve.png and run.json into the run folder. Throws InputError for an
/// unusable teacher checkpoint or out-of-range hyperparameters.
TrainResult run_imitation_training(const TrainOptions& options, TrainProfile profile, std::ostream* progress);

}  // namespace offroad::learning
