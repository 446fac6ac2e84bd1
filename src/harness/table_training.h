// `offroad table --retrain [missing|all]` and `--profile quick`: what the table's learned rows need
// trained, in the order the methods depend on each other (the teacher before every method that
// learns from it), and the runs themselves (learning/training_pipeline.h).
#pragma once

#include <filesystem>
#include <iosfwd>
#include <string>
#include <vector>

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

/// Runs the jobs in order with the training profile ("quick" or "full"). Each run's progress goes to
/// <out>/train.log and a line per run to `log`. A run that fails is reported and the rest still run
/// (the rows that needed it then fail in the table, naming the missing checkpoint); a student whose
/// teacher failed is not started. Stops between runs when `stop` is requested.
TableTrainingResult run_table_training(const std::vector<TrainingJob>& jobs, const std::string& profile,
                                       std::ostream& log, StopRequest* stop = nullptr);

}  // namespace offroad
