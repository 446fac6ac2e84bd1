// The cross-entropy method on the planning model: sample sequences from a per-step Gaussian, keep
// the elite fraction with the lowest cost, refit the mean and standard deviation to the elites (the
// deviation floored so the search never collapses), repeat. The plan is the lowest-cost sequence seen
// (each iteration's mean is one of its samples), and the next plan's mean starts from it, shifted.
#pragma once

#include <string>
#include <vector>

#include "planning/planner.h"

namespace offroad {

class CemPlanner : public Planner {
 public:
  explicit CemPlanner(std::string name = "cem", const Defaults& defaults = cem_defaults());
  /// The shared defaults with several iterations (the budget is split over them).
  static Defaults cem_defaults();

 protected:
  void configure_algorithm(const Parameters& params) override;
  void optimise(const PlanRequest& request, const ModelState& start, const RolloutTarget& target) override;
  int minimum_samples() const override;

 private:
  double elite_fraction_ = 0.1, sigma_floor_ = 0.05, refit_rate_ = 1.0;
  std::vector<float> sigma_steer_, sigma_throttle_, best_steer_, best_throttle_;
  std::vector<int> order_;
};

}  // namespace offroad
