// `offroad train <method>`: the table of training methods and the entry points over it.
//
// Each learned row of the comparison is one TrainingMethod: its name, a one-line description
// (`offroad train --help` lists them), whether it learns from the frozen teacher, the recipe that
// trains it (training_run.h; one train_<recipe>.cc each) and the controller its checkpoint drives
// (learned_controllers.h registers one per row). run_training() does the preamble every recipe
// shares (TrainingRun) and hands the run to the method's recipe.
//
// Profiles ("quick": the whole pipeline in seconds, for CI; "full": the benchmark's training run)
// are TrainProfile values (training_options.h), documented in docs/learning.md. A run writes into
// its folder: policy.ckpt (also every checkpoint_every iterations), training.csv,
// learning_curve.png and run.json (the profile, the hyperparameters and the figures of the run).
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "learning/policy_checkpoint.h"
#include "learning/training_options.h"

namespace offroad::learning {

class TrainingRun;

struct TrainingMethod {
  std::string name;
  std::string description;      ///< one line: what the recipe trains on, for `offroad train --help`
  bool learns_from_teacher = false;  ///< needs TrainOptions::teacher (the frozen teacher's checkpoint)
  /// Why --student-base, --student-sensor and --student-guidance do not apply to this student
  /// (null: they do). The teacher refuses them for being no student.
  const char* fixed_student_inputs = nullptr;
  TrainResult (*recipe)(TrainingRun& run) = nullptr;
  PolicyRole role = PolicyRole::student;  ///< of the policy trained, and so of its controller
  std::string controller_description;     ///< the controller's line in `offroad list`
  /// Its recipe writes a resume state with every checkpoint, so `--resume` continues it (a method
  /// without refuses --resume, naming itself).
  bool resumable = false;
};

/// Every training method, in the order a full retrain runs them (the teacher first).
const std::vector<TrainingMethod>& training_method_table();
/// The method named `name`; InputError naming it and listing the known ones otherwise.
const TrainingMethod& training_method(const std::string& name);

/// The methods' names, in the table's order.
const std::vector<std::string>& training_methods();
/// Whether a method learns from the frozen teacher's checkpoint (TrainOptions::teacher); false for
/// a name not in the table.
bool learns_from_teacher(const std::string& method);

/// Runs one training. Progress lines (steps/s, ETA) go to `progress` (may be null). Throws
/// InputError for an unknown method or profile, or an unusable teacher checkpoint.
TrainResult run_training(const TrainOptions& options, std::ostream* progress);

}  // namespace offroad::learning
