// The table's training step, above the harness (which evaluates) and learning (which trains):
// `offroad table --retrain [missing|all]` and `--profile quick`: what a profile means for a table run,
// what the table's learned rows need trained, in the order the methods depend on each other (the
// teacher before every method that learns from it), and the runs themselves
// (learning/training_pipeline.h).
#pragma once

#include <filesystem>
#include <iosfwd>
#include <string>
#include <vector>

#include "harness/stop_request.h"
#include "harness/table.h"

namespace offroad {

enum class Retrain { none, missing, all };
/// "missing" or "all" (the values of --retrain); throws InputError naming the value otherwise.
Retrain parse_retrain(const std::string& value);

struct TrainingJob {
  std::string method;
  uint64_t seed = 0;
  std::filesystem::path out;      ///< <baselines>/<folder>/seed<S>/
  std::filesystem::path teacher;  ///< methods that learn from the teacher: <baselines>/teacher/seed0/policy.ckpt
  std::string student_base, student_sensor, student_guidance, teacher_base;  ///< the row's train options (empty: the profile's)
};

/// The trainings that `rows` need: every (folder, seed) of a learned row, and the teacher seed 0
/// whenever any of them learns from it, teacher first. Retrain::missing keeps the jobs whose
/// checkpoint does not exist yet; Retrain::none gives none. Every student seed learns from the one
/// teacher (seed 0), as the bundled checkpoints do.
std::vector<TrainingJob> plan_table_training(const std::vector<TableRow>& rows, const std::filesystem::path& baselines,
                                             Retrain mode);

struct TableTrainingResult {
  int trained = 0;
  std::vector<std::string> failures;  ///< "<method> seed <S>: <error>"
};

/// What --profile means for a table run, applied to `config` and `mode` before the rows are planned:
/// "full" (the bundled checkpoints, every route) changes nothing; "quick" (a tiny version of the whole
/// pipeline) reads and trains the checkpoints in <out>/baselines/ when no baselines folder is set,
/// runs one route per suite unless `routes_given`, and trains what is missing unless a --retrain mode
/// was given. Throws InputError naming any other profile.
void apply_table_profile(const std::string& profile, bool routes_given, TableConfig& config, Retrain& mode);

/// Runs the jobs in order with the training profile ("quick" or "full"). Each run's progress goes to
/// <out>/train.log and a line per run to `log`. A run that fails is reported and the rest still run
/// (the rows that needed it then fail in the table, naming the missing checkpoint); a student whose
/// teacher failed is not started. Stops between runs when `stop` is requested.
TableTrainingResult run_table_training(const std::vector<TrainingJob>& jobs, const std::string& profile,
                                       std::ostream& log, StopRequest* stop = nullptr);

/// The table's training step: plans what `config`'s rows need under `mode` and, if anything, runs it
/// with `profile` (run_table_training, lines to `log`). Training happens before the table, so a
/// sharded table refuses it (InputError: train first, then run the shards).
TableTrainingResult train_table_rows(const TableConfig& config, Retrain mode, const std::string& profile,
                                     std::ostream& log);

}  // namespace offroad
