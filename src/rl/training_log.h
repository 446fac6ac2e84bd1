// Training logs with the same keys for every algorithm: a per-iteration CSV, a learning-curve PNG
// (return and success rate against environment steps) and a one-line terminal progress report.
#pragma once

#include <chrono>
#include <deque>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "core/paths.h"
#include "rl/vec_env.h"

namespace offroad::rl {

/// One training iteration. Losses an algorithm does not have are NaN (written as empty CSV cells).
struct IterationStats {
  long long iteration = 0;
  long long env_steps = 0;          ///< cumulative
  long long episodes = 0;           ///< cumulative episodes finished
  double episodic_return = 0.0;     ///< mean over the last `window` finished episodes (NaN if none yet)
  double episodic_length = 0.0;
  double success_rate = 0.0;        ///< over the same window
  double policy_loss = 0.0;         ///< PPO clipped surrogate, mean over student minibatches
  double value_loss = 0.0;
  double entropy = 0.0;
  double tad_loss = 0.0;            ///< L_TAD, mean over teacher minibatches
  double approx_kl = 0.0;
  double clip_fraction = 0.0;
  double explained_variance = 0.0;
  double learning_rate = 0.0;
  int student_minibatches = 0;
  int teacher_minibatches = 0;
  double steps_per_second = 0.0;    ///< environment steps per wall-clock second, whole iteration
  double wall_time_s = 0.0;         ///< cumulative
  /// L_BC toward the teacher's actions (ppo+bc: the BC term; bc, dagger: the whole loss).
  double bc_loss = std::numeric_limits<double>::quiet_NaN();
  /// IQL's Q regression loss; SAC's twin-Q loss L_Q.
  double q_loss = std::numeric_limits<double>::quiet_NaN();
  /// SAC: the entropy coefficient (mean over the iteration's updates).
  double alpha = std::numeric_limits<double>::quiet_NaN();
  /// SAC+teacher: the share of sampled transitions that came from the teacher's half.
  double teacher_sample_fraction = std::numeric_limits<double>::quiet_NaN();
};

/// Every loss and statistic NaN, the counters 0: the start of an iteration's record for an
/// algorithm that fills in only what it has.
IterationStats blank_iteration_stats();

/// The last finished episodes of a training run, whose means every algorithm logs the same way.
class RecentEpisodes {
 public:
  /// Keeps at most `window` episodes, the newest.
  explicit RecentEpisodes(int window) : window_(window) {}
  void add(const EpisodeSummary& episode);
  /// stats' episodic_return, episodic_length and success_rate: the means over the kept episodes,
  /// NaN while none has finished.
  void summarise(IterationStats& stats) const;
  /// The kept episodes, oldest first (what a resume state stores; add() them back in order).
  const std::deque<EpisodeSummary>& episodes() const { return episodes_; }

 private:
  int window_;
  std::deque<EpisodeSummary> episodes_;
};

/// stats.steps_per_second (the iteration's `env_steps` over its wall time, from `iteration_start`)
/// and stats.wall_time_s (since `run_start`), both to now.
void set_iteration_timing(IterationStats& stats, double env_steps, std::chrono::steady_clock::time_point iteration_start,
                          std::chrono::steady_clock::time_point run_start);

/// The CSV column names, in order.
const std::vector<std::string>& iteration_csv_keys();
/// One CSV row (no newline) in iteration_csv_keys() order.
std::string iteration_csv_row(const IterationStats& stats);

/// "iter 3/10 | steps 3072/10240 | return 1.23 | success 0.40 | 2345 steps/s | ETA 0:00:03".
std::string progress_line(const IterationStats& stats, long long total_iterations, long long total_steps);

/// The learning curve's x axis: environment steps, or gradient steps (the running sum of
/// student_minibatches + teacher_minibatches) for learners that train on a fixed dataset.
enum class CurveAxis { env_steps, gradient_steps };

/// Draws return (left axis) and success rate (right axis, [0, 1]) against `axis` and writes a
/// PNG. Throws InputError naming the file if it cannot be written.
void write_learning_curve(const std::vector<IterationStats>& history, const std::string& title,
                          const std::filesystem::path& file, CurveAxis axis = CurveAxis::env_steps);

/// Appends iterations to a CSV file (header written on open) and keeps them for the curve.
class TrainingLog {
 public:
  /// Truncates `csv_file` and writes the header. Every write is checked: a failure throws
  /// InputError naming the file, and the rows already written stay whole.
  explicit TrainingLog(const std::filesystem::path& csv_file);
  /// A resumed run's log: `csv_file` rewritten as the header and the rows of `kept` (the iterations
  /// up to the resumed checkpoint; rows the stopped run wrote after it are dropped), then appended to.
  TrainingLog(const std::filesystem::path& csv_file, const std::vector<IterationStats>& kept);
  void append(const IterationStats& stats);
  const std::vector<IterationStats>& history() const { return history_; }

 private:
  AppendFile out_;
  std::vector<IterationStats> history_;
};

}  // namespace offroad::rl
