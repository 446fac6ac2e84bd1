// The two baselines of the simulation core: `pid` follows the route's reference path; `straight`
// aims the same tracker straight at the goal (the naive baseline the suites must defeat).
#pragma once

#include <memory>

#include "control/pid_tracker.h"
#include "offroad/controller.h"

namespace offroad {

class PathTrackingController : public Controller {
 public:
  enum class Mode { reference_path, straight_to_goal };
  explicit PathTrackingController(Mode mode);
  std::string name() const override { return mode_ == Mode::reference_path ? "pid" : "straight"; }
  ObservationSpec observation_spec() const override { return {}; }
  void reset(const EpisodeContext& context) override;
  PlanView plan_view() const override;

 protected:
  Action decide(const Observation& observation) override;

 private:
  Mode mode_;
  PidTracker tracker_;
};

}  // namespace offroad
