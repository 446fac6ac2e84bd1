// `offroad train teacher|tadpo|ppo`: the whole recipe of each learned row in one place.
//
//   teacher  PPO on the privileged observation (DrivingObservationKind::teacher)
//   tadpo    the frozen teacher fills the teacher buffer once (student observations recorded), then
//            PPO + TAD minibatches on the student observation (docs/method.md, "The TADPO objective")
//   ppo      PPO on the student observation, the same reward: the paper's "vanilla PPO" row
//   ppo+bc   PPO on the student observation plus a BC term on the teacher buffer (trainer.h)
//   bc, dagger, iql   imitation_training.h
//
// Profiles ("quick": the whole pipeline in seconds, for CI; "full": the benchmark's training run)
// are TrainProfile values, documented in docs/learning.md. A run writes into its folder:
// policy.ckpt (also every checkpoint_every iterations), training.csv, learning_curve.png and
// run.json (the profile, the hyperparameters and the figures of the run).
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "learning/training_options.h"

namespace offroad::learning {

/// The methods `offroad train` knows, in the order a full retrain runs them (the teacher first).
const std::vector<std::string>& training_methods();
/// Whether a method learns from the frozen teacher's checkpoint (TrainOptions::teacher): all but
/// teacher, ppo and sac.
bool learns_from_teacher(const std::string& method);

/// Runs one training. Progress lines (steps/s, ETA) go to `progress` (may be null). Throws
/// InputError for an unknown method or profile, or an unusable teacher checkpoint.
TrainResult run_training(const TrainOptions& options, std::ostream* progress);

}  // namespace offroad::learning
