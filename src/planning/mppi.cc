#include "planning/mppi.h"

#include <algorithm>
#include <cmath>

namespace offroad {

MppiPlanner::MppiPlanner(std::string name, const Defaults& defaults) : Planner(std::move(name), defaults) {
  parameters_.number("temperature", 0.2, 1e-9, 1e9, "lambda of the importance weights softmax(-(S - min S) / lambda)")
      .integer("smoothing_window", 1, 1, 101, "moving-average window over the update, steps (1: none)")
      .number("policy_share", 0.5, 0.0, 1.0,
              "RL+MPPI: share of the samples drawn around the rolled-out policy instead of the warm start");
}

void MppiPlanner::configure_algorithm(const Parameters& p) {
  temperature_ = p.get_number("temperature");
  smoothing_window_ = static_cast<int>(p.get_integer("smoothing_window"));
  if (smoothing_window_ % 2 == 0) throw input_error("smoothing_window", "must be odd, got " + std::to_string(smoothing_window_));
  policy_share_ = p.get_number("policy_share");
}

void moving_average(std::vector<float>& values, int window) {
  const int half = window / 2, n = static_cast<int>(values.size());
  if (half == 0 || n == 0) return;
  const std::vector<float> in = values;
  for (int i = 0; i < n; ++i) {
    const int a = std::max(0, i - half), b = std::min(n - 1, i + half);
    double sum = 0;
    for (int j = a; j <= b; ++j) sum += in[j];
    values[i] = static_cast<float>(sum / (b - a + 1));
  }
}

namespace {
// values[k] = clamp(mean + sigma * values[k]) for k in [begin, end): one row of a chunk's noise
// turned into commands
void perturb(float* __restrict values, int begin, int end, float mean, float sigma) {
  for (int k = begin; k < end; ++k) values[k] = std::clamp(mean + sigma * values[k], -1.0f, 1.0f);
}
}  // namespace

void MppiPlanner::optimise(const PlanRequest& request, const ModelState& start, const RolloutTarget& target) {
  const int H = horizon(), N = samples();
  std::vector<float>& us = nominal_steer();
  std::vector<float>& ut = nominal_throttle();

  // RL+MPPI: the policy's own sequence through the model is the second mean
  int policy_samples = 0;
  if (policy_) {
    policy_->begin(request, target, model());
    const std::vector<Action> seq = roll_out_policy(*policy_, model(), start, target, H);
    policy_steer_.resize(H);
    policy_throttle_.resize(H);
    for (int t = 0; t < H; ++t) {
      policy_steer_[t] = static_cast<float>(seq[t].steer);
      policy_throttle_[t] = static_cast<float>(seq[t].throttle);
    }
    policy_samples = std::clamp(static_cast<int>(std::lround(policy_share_ * N)), 1, N - 1);
  }
  const float ss = static_cast<float>(steer_sigma()), ts = static_cast<float>(throttle_sigma());

  for (int it = 0; it < iterations(); ++it) {
    // samples [0, policy_samples) perturb the policy's sequence, the rest the nominal; the first of each
    // group is its mean unperturbed, so the weighted average can never be worse than keeping it
    auto fill = [&](int first, int n, float* steer, float* throttle, size_t stride, Rng&) {
      const int split = std::clamp(policy_samples - first, 0, n);
      for (int t = 0; t < H; ++t) {
        if (split > 0) {
          perturb(steer + t * stride, 0, split, policy_steer_[t], ss);
          perturb(throttle + t * stride, 0, split, policy_throttle_[t], ts);
        }
        perturb(steer + t * stride, split, n, us[t], ss);
        perturb(throttle + t * stride, split, n, ut[t], ts);
      }
      for (const int mean_sample : {0, policy_samples})
        if (mean_sample >= first && mean_sample < first + n) {
          const bool around_policy = mean_sample < policy_samples;
          for (int t = 0; t < H; ++t) {
            steer[t * stride + mean_sample - first] = std::clamp(around_policy ? policy_steer_[t] : us[t], -1.0f, 1.0f);
            throttle[t * stride + mean_sample - first] =
                std::clamp(around_policy ? policy_throttle_[t] : ut[t], -1.0f, 1.0f);
          }
        }
    };
    const SampleSet& set = sample_and_evaluate(N, start, target, fill);

    // importance weights over all samples
    const float min_cost = *std::min_element(set.costs.begin(), set.costs.end());
    weights_.resize(N);
    double total = 0;
    for (int k = 0; k < N; ++k) total += weights_[k] = std::exp(-(set.costs[k] - min_cost) / temperature_);
    for (double& w : weights_) w /= total;

    // the update: weighted average of the sampled sequences minus the nominal (= the weighted average
    // of the perturbations the samples added, after clamping), smoothed over time, added to it
    delta_steer_.assign(H, 0.0f);
    delta_throttle_.assign(H, 0.0f);
    for (int t = 0; t < H; ++t) {
      const float* s_row = set.steer.data() + static_cast<size_t>(t) * N;
      const float* t_row = set.throttle.data() + static_cast<size_t>(t) * N;
      double a = 0, b = 0;
      for (int k = 0; k < N; ++k) {
        a += weights_[k] * s_row[k];
        b += weights_[k] * t_row[k];
      }
      delta_steer_[t] = static_cast<float>(a - us[t]);
      delta_throttle_[t] = static_cast<float>(b - ut[t]);
    }
    moving_average(delta_steer_, smoothing_window_);
    moving_average(delta_throttle_, smoothing_window_);
    for (int t = 0; t < H; ++t) {
      us[t] = std::clamp(us[t] + delta_steer_[t], -1.0f, 1.0f);
      ut[t] = std::clamp(ut[t] + delta_throttle_[t], -1.0f, 1.0f);
    }
  }
}

}  // namespace offroad
