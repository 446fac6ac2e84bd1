// The model-based controllers: a planner replanned when due, the PID tracker on its waypoints.
//
//   mppi-d+pid, cem-d+pid, rlmppi-d+pid     dense planners at the default budget
//   mppi-d*+pid, cem-d*+pid, rlmppi-d*+pid  the same under the real-time budget (1/16 of it)
//   mppi-s+pid                               the sparse global planner alone
//
// Parameters: the dense planner's under the prefix "dense_", the sparse planner's under "sparse_",
// the tracker's ("tracker_*"), and the controller's own (replan periods, guidance source).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "control/pid_tracker.h"
#include "offroad/controller.h"
#include "offroad/registry.h"
#include "planning/planner.h"
#include "planning/sparse_planner.h"

namespace offroad {

/// The dense real-time budget is this fraction of the dense default.
constexpr long long kDenseBudget = 400000;
constexpr long long kRealTimeBudget = kDenseBudget / 16;

class PlannerController : public Controller {
 public:
  enum class Algorithm { mppi, cem, rlmppi, sparse_only };
  PlannerController(std::string name, Algorithm algorithm, bool real_time_budget);
  std::string name() const override { return name_; }
  ObservationSpec observation_spec() const override { return {}; }
  void reset(const EpisodeContext& context) override;
  PlanView plan_view() const override;

  /// The dense planner (null for mppi-s+pid) and the sparse one (null unless used).
  const Planner* dense_planner() const { return dense_.get(); }
  const Planner* sparse_planner() const { return sparse_.get(); }

 protected:
  Action decide(const Observation& observation) override;

 private:
  void replan_sparse(const ModelState& state, double time);

  std::string name_;
  Algorithm algorithm_;
  std::unique_ptr<Planner> dense_;
  std::unique_ptr<SparsePlanner> sparse_;
  PidTracker tracker_;
  const Route* route_ = nullptr;
  VehicleInfo vehicle_;
  double replan_period_ = 0.2, sparse_period_ = 10.0, sparse_deviation_ = 8.0;
  bool use_sparse_guidance_ = false;
  double dense_time_ = 0, sparse_time_ = 0, planned_speed_ = -1;
  bool have_dense_ = false, have_sparse_ = false;
  std::vector<Vec2> sparse_waypoints_;
  Plan dense_plan_;
};

/// Adds the seven planner controllers to `registry`.
void register_planning_controllers(ControllerRegistry& registry);

}  // namespace offroad
