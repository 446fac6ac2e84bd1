#include "planning/cem.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace offroad {

Planner::Defaults CemPlanner::cem_defaults() {
  Defaults d;
  d.iterations = 3;
  d.steer_sigma = 0.4;
  d.throttle_sigma = 0.4;
  return d;
}

CemPlanner::CemPlanner(std::string name, const Defaults& defaults) : Planner(std::move(name), defaults) {
  parameters_.number("elite_fraction", 0.1, 1e-6, 1.0, "share of the samples refitted to, in (0, 1]")
      .number("sigma_floor", 0.05, 0.0, 2.0, "smallest standard deviation after a refit")
      .number("refit_rate", 0.8, 1e-6, 1.0, "blend of the refitted mean and deviation into the old (1: replace)");
}

void CemPlanner::configure_algorithm(const Parameters& p) {
  elite_fraction_ = p.get_number("elite_fraction");
  sigma_floor_ = p.get_number("sigma_floor");
  refit_rate_ = p.get_number("refit_rate");
}

// A refit needs at least two elites; reset() reports a budget too small for that.
int CemPlanner::minimum_samples() const { return std::max(2, static_cast<int>(std::ceil(2.0 / elite_fraction_))); }

void CemPlanner::optimise(const PlanRequest& request, const ModelState& start, const RolloutTarget& target) {
  const int H = horizon(), N = samples();
  std::vector<float>& mean_s = nominal_steer();
  std::vector<float>& mean_t = nominal_throttle();
  // every plan restarts the deviation: the warm start carries the mean only
  sigma_steer_.assign(H, static_cast<float>(steer_sigma()));
  sigma_throttle_.assign(H, static_cast<float>(throttle_sigma()));
  const int elites = std::clamp(static_cast<int>(std::ceil(elite_fraction_ * N)), 1, N);
  const float floor = static_cast<float>(sigma_floor_), rate = static_cast<float>(refit_rate_);
  float best_cost = std::numeric_limits<float>::infinity();
  best_steer_.resize(H);
  best_throttle_.resize(H);

  for (int it = 0; it < iterations(); ++it) {
    auto fill = [&](int first, int n, float* steer, float* throttle, size_t stride, Rng&) {
      for (int t = 0; t < H; ++t) {
        float* __restrict s = steer + t * stride;
        float* __restrict u = throttle + t * stride;
        const float ms = mean_s[t], mt = mean_t[t], ss = sigma_steer_[t], st = sigma_throttle_[t];
        for (int k = 0; k < n; ++k) {
          s[k] = std::clamp(ms + ss * s[k], -1.0f, 1.0f);
          u[k] = std::clamp(mt + st * u[k], -1.0f, 1.0f);
        }
        if (first == 0) {   // the current mean itself competes
          s[0] = std::clamp(ms, -1.0f, 1.0f);
          u[0] = std::clamp(mt, -1.0f, 1.0f);
        }
      }
    };
    const SampleSet& set = sample_and_evaluate(N, start, target, fill);

    // elites: the lowest costs, ties broken by index so the choice is deterministic
    order_.resize(N);
    std::iota(order_.begin(), order_.end(), 0);
    std::partial_sort(order_.begin(), order_.begin() + elites, order_.end(), [&](int a, int b) {
      return set.costs[a] < set.costs[b] || (set.costs[a] == set.costs[b] && a < b);
    });
    if (set.costs[order_[0]] < best_cost) {
      best_cost = set.costs[order_[0]];
      for (int t = 0; t < H; ++t) {
        best_steer_[t] = set.steer[static_cast<size_t>(t) * N + order_[0]];
        best_throttle_[t] = set.throttle[static_cast<size_t>(t) * N + order_[0]];
      }
    }
    for (int t = 0; t < H; ++t) {
      const float* s_row = set.steer.data() + static_cast<size_t>(t) * N;
      const float* t_row = set.throttle.data() + static_cast<size_t>(t) * N;
      double ms = 0, mt = 0;
      for (int e = 0; e < elites; ++e) {
        ms += s_row[order_[e]];
        mt += t_row[order_[e]];
      }
      ms /= elites;
      mt /= elites;
      double vs = 0, vt = 0;
      for (int e = 0; e < elites; ++e) {
        vs += (s_row[order_[e]] - ms) * (s_row[order_[e]] - ms);
        vt += (t_row[order_[e]] - mt) * (t_row[order_[e]] - mt);
      }
      const float sd_s = std::max(floor, static_cast<float>(std::sqrt(vs / elites)));
      const float sd_t = std::max(floor, static_cast<float>(std::sqrt(vt / elites)));
      mean_s[t] += rate * (static_cast<float>(ms) - mean_s[t]);
      mean_t[t] += rate * (static_cast<float>(mt) - mean_t[t]);
      sigma_steer_[t] += rate * (sd_s - sigma_steer_[t]);
      sigma_throttle_[t] += rate * (sd_t - sigma_throttle_[t]);
    }
  }
  // the refitted mean can sit between two modes (left and right of a boulder); the plan is the best
  // sequence seen, which commits to one, and the next plan's mean starts there
  mean_s = best_steer_;
  mean_t = best_throttle_;
}

}  // namespace offroad
