// `offroad train sac|sac+teacher`: the SAC rows' recipe (run_training dispatches here).
//
//   sac          SAC on the student observation, the same reward as PPO / TADPO
//   sac+teacher  the frozen teacher (baselines/teacher/seed0/policy.ckpt) first drives with its
//                privileged inputs while the student's observations are recorded; those
//                teacher_fraction x replay_capacity transitions are frozen into the replay
//                buffer (sac.h), then SAC trains as `sac` does
//
// Writes policy.ckpt (also every checkpoint_every iterations), training.csv, learning_curve.png
// and run.json into the run folder, like the other methods.
#pragma once

#include <ostream>

#include "learning/training_options.h"

namespace offroad::learning {

/// Runs `options.method` ("sac" or "sac+teacher") with `profile`. Throws InputError for an
/// unusable teacher checkpoint or out-of-range hyperparameters.
TrainResult run_sac_training(const TrainOptions& options, TrainProfile profile, std::ostream* progress);

}  // namespace offroad::learning
