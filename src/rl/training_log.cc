#include "rl/training_log.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/paths.h"
#include "offroad/error.h"

namespace offroad::rl {

namespace {

std::string cell(double value) {
  if (!std::isfinite(value)) return "";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.6g", value);
  return buffer;
}

std::string clock_text(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const long long s = static_cast<long long>(seconds + 0.5);
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%lld:%02lld:%02lld", s / 3600, (s / 60) % 60, s % 60);
  return buffer;
}

}  // namespace

const std::vector<std::string>& iteration_csv_keys() {
  static const std::vector<std::string> keys = {
      "iteration",   "env_steps",     "episodes",      "episodic_return",    "episodic_length",
      "success_rate", "policy_loss",  "value_loss",    "entropy",            "tad_loss",
      "approx_kl",   "clip_fraction", "explained_variance", "learning_rate", "student_minibatches",
      "teacher_minibatches", "steps_per_second", "wall_time_s", "bc_loss", "q_loss",
      "alpha", "teacher_sample_fraction"};
  return keys;
}

std::string iteration_csv_row(const IterationStats& s) {
  const std::vector<std::string> cells = {
      std::to_string(s.iteration), std::to_string(s.env_steps), std::to_string(s.episodes),
      cell(s.episodic_return),     cell(s.episodic_length),     cell(s.success_rate),
      cell(s.policy_loss),         cell(s.value_loss),          cell(s.entropy),
      cell(s.tad_loss),            cell(s.approx_kl),           cell(s.clip_fraction),
      cell(s.explained_variance),  cell(s.learning_rate),       std::to_string(s.student_minibatches),
      std::to_string(s.teacher_minibatches), cell(s.steps_per_second), cell(s.wall_time_s),
      cell(s.bc_loss),             cell(s.q_loss),              cell(s.alpha),
      cell(s.teacher_sample_fraction)};
  std::string row;
  for (size_t i = 0; i < cells.size(); ++i) row += (i ? "," : "") + cells[i];
  return row;
}

IterationStats blank_iteration_stats() {
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  IterationStats s;
  s.episodic_return = s.episodic_length = s.success_rate = nan;
  s.policy_loss = s.value_loss = s.entropy = s.tad_loss = s.approx_kl = s.clip_fraction = nan;
  s.explained_variance = s.learning_rate = s.steps_per_second = nan;
  return s;
}

std::string progress_line(const IterationStats& s, long long total_iterations, long long total_steps) {
  const double remaining = double(std::max(0LL, total_steps - s.env_steps));
  const double eta = s.steps_per_second > 0 ? remaining / s.steps_per_second : std::numeric_limits<double>::quiet_NaN();
  char buffer[256];
  std::snprintf(buffer, sizeof buffer, "iter %lld/%lld | steps %lld/%lld | return %s | success %s | %.0f steps/s | ETA %s",
                s.iteration, total_iterations, s.env_steps, total_steps,
                std::isfinite(s.episodic_return) ? cell(s.episodic_return).c_str() : "-",
                std::isfinite(s.success_rate) ? cell(s.success_rate).c_str() : "-", s.steps_per_second,
                clock_text(eta).c_str());
  return buffer;
}

void write_learning_curve(const std::vector<IterationStats>& history, const std::string& title,
                          const std::filesystem::path& file, CurveAxis x_axis) {
  std::vector<double> xs;
  double gradient_steps = 0;
  for (const IterationStats& s : history) {
    gradient_steps += s.student_minibatches + s.teacher_minibatches;
    xs.push_back(x_axis == CurveAxis::env_steps ? double(s.env_steps) : gradient_steps);
  }
  const int width = 800, height = 480, left = 70, right = 70, top = 40, bottom = 50;
  cv::Mat image(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int plot_w = width - left - right, plot_h = height - top - bottom;
  double max_steps = 1, lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (size_t k = 0; k < history.size(); ++k) {
    const IterationStats& s = history[k];
    max_steps = std::max(max_steps, xs[k]);
    if (std::isfinite(s.episodic_return)) {
      lo = std::min(lo, s.episodic_return);
      hi = std::max(hi, s.episodic_return);
    }
  }
  if (!std::isfinite(lo)) lo = 0, hi = 1;
  if (hi - lo < 1e-9) lo -= 0.5, hi += 0.5;
  const double pad = 0.05 * (hi - lo);
  lo -= pad;
  hi += pad;
  auto px = [&](double steps) { return left + static_cast<int>(std::lround(plot_w * steps / max_steps)); };
  auto py = [&](double fraction) { return top + static_cast<int>(std::lround(plot_h * (1.0 - fraction))); };

  const cv::Scalar axis(60, 60, 60), grid(225, 225, 225), blue(180, 90, 20), orange(20, 130, 240);
  for (int k = 0; k <= 4; ++k) {
    const int y = py(k / 4.0);
    cv::line(image, {left, y}, {left + plot_w, y}, grid, 1);
    cv::putText(image, cell(lo + (hi - lo) * k / 4.0), {5, y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, blue, 1, cv::LINE_AA);
    cv::putText(image, cell(k / 4.0), {left + plot_w + 8, y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, orange, 1, cv::LINE_AA);
  }
  for (int k = 0; k <= 4; ++k) {
    const int x = px(max_steps * k / 4.0);
    cv::putText(image, cell(max_steps * k / 4.0), {x - 20, top + plot_h + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.4, axis, 1,
                cv::LINE_AA);
  }
  cv::rectangle(image, {left, top}, {left + plot_w, top + plot_h}, axis, 1);
  cv::putText(image, title, {left, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.6, axis, 1, cv::LINE_AA);
  cv::putText(image, x_axis == CurveAxis::env_steps ? "env steps" : "gradient steps", {left + plot_w / 2 - 30, height - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.5, axis, 1,
              cv::LINE_AA);
  cv::putText(image, "return", {left + 5, top + 15}, cv::FONT_HERSHEY_SIMPLEX, 0.45, blue, 1, cv::LINE_AA);
  cv::putText(image, "success rate", {left + plot_w - 100, top + 15}, cv::FONT_HERSHEY_SIMPLEX, 0.45, orange, 1,
              cv::LINE_AA);

  std::vector<cv::Point> returns, success;
  for (size_t k = 0; k < history.size(); ++k) {
    const IterationStats& s = history[k];
    if (!std::isfinite(s.episodic_return)) continue;
    returns.emplace_back(px(xs[k]), py((s.episodic_return - lo) / (hi - lo)));
    success.emplace_back(px(xs[k]), py(std::clamp(s.success_rate, 0.0, 1.0)));
  }
  if (returns.size() > 1) {
    cv::polylines(image, returns, false, blue, 2, cv::LINE_AA);
    cv::polylines(image, success, false, orange, 2, cv::LINE_AA);
  }
  std::vector<uchar> png;
  if (!cv::imencode(".png", image, png)) throw InputError("learning curve: cannot encode " + file.string());
  write_file_atomic(file, std::string(png.begin(), png.end()));
}

TrainingLog::TrainingLog(const std::filesystem::path& csv_file) : TrainingLog(csv_file, {}) {}

TrainingLog::TrainingLog(const std::filesystem::path& csv_file, const std::vector<IterationStats>& kept)
    : out_(csv_file, AppendFile::Mode::truncate), history_(kept) {
  const auto& keys = iteration_csv_keys();
  std::string text;
  for (size_t i = 0; i < keys.size(); ++i) text += (i ? "," : "") + keys[i];
  text += "\n";
  for (const IterationStats& stats : kept) text += iteration_csv_row(stats) + "\n";
  out_.write(text);
}

void TrainingLog::append(const IterationStats& stats) {
  out_.write(iteration_csv_row(stats) + "\n");
  history_.push_back(stats);
}

void RecentEpisodes::add(const EpisodeSummary& episode) {
  episodes_.push_back(episode);
  if (static_cast<int>(episodes_.size()) > window_) episodes_.pop_front();
}

void RecentEpisodes::summarise(IterationStats& stats) const {
  if (episodes_.empty()) {
    stats.episodic_return = stats.episodic_length = stats.success_rate = std::numeric_limits<double>::quiet_NaN();
    return;
  }
  double ret = 0, len = 0, succ = 0;
  for (const EpisodeSummary& e : episodes_) ret += e.episode_return, len += e.length, succ += e.success ? 1 : 0;
  stats.episodic_return = ret / episodes_.size();
  stats.episodic_length = len / episodes_.size();
  stats.success_rate = succ / episodes_.size();
}

void set_iteration_timing(IterationStats& stats, double env_steps, std::chrono::steady_clock::time_point iteration_start,
                          std::chrono::steady_clock::time_point run_start) {
  const auto now = std::chrono::steady_clock::now();
  const double seconds = std::chrono::duration<double>(now - iteration_start).count();
  stats.steps_per_second = seconds > 0 ? env_steps / seconds : 0.0;
  stats.wall_time_s = std::chrono::duration<double>(now - run_start).count();
}

}  // namespace offroad::rl
