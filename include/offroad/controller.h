// The controller interface: everything the harness drives, built-in or loaded from a plugin.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "offroad/observation.h"
#include "offroad/parameters.h"
#include "offroad/scenario.h"
#include "offroad/terrain.h"

namespace offroad {

/// Fixed facts about the simulated vehicle that a controller may plan with.
struct VehicleInfo {
  double wheelbase = 2.9;          ///< metres
  double track = 1.65;             ///< metres
  double max_steer_angle = 0.6;    ///< radians, the bicycle-equivalent angle at steer = 1
  double max_speed = 15.0;         ///< m/s, the drive's top-speed limit
  double max_acceleration = 3.0;   ///< m/s^2 on flat ground at full throttle, roughly
  double max_deceleration = 6.0;   ///< m/s^2 under full braking, roughly
  double steer_rate = 1.5;         ///< 1/s: how fast the steer command's effect can change
  double cg_height = 0.9;          ///< metres above ground
  double mass = 2000.0;            ///< kg
};

/// What a controller is told when an episode starts.
struct EpisodeContext {
  const Route* route = nullptr;       ///< the route to drive
  const Terrain* terrain = nullptr;   ///< the map (planners use it; learned students do not need to)
  VehicleInfo vehicle;
  double control_dt = 0.1;            ///< seconds between act() calls
  uint64_t seed = 0;                  ///< seed for every random stream the controller owns
};

/// What a controller is currently planning to do, for drawing into videos. Optional.
struct PlanView {
  std::vector<Vec2> waypoints;        ///< world frame
  std::vector<Vec2> predicted_path;   ///< world frame
};

/// A driving controller. The harness creates one per episode thread, calls reset() at the start of
/// each episode and act() once per control step; act() is timed as the time per decision.
class Controller {
 public:
  virtual ~Controller() = default;

  /// The registry name, e.g. "pid".
  virtual std::string name() const = 0;
  /// What the harness must compute for act(). Asked once after reset().
  virtual ObservationSpec observation_spec() const = 0;
  /// Starts an episode. The context's pointers stay valid until the next reset(). Throw InputError
  /// (offroad/error.h) when the controller cannot run at all, e.g. a missing model file: the harness
  /// resets one controller before the first episode and stops the run with that message (exit 2).
  /// Any other exception is a fault of the episode, recorded as its controller_error.
  virtual void reset(const EpisodeContext& context) = 0;
  /// Chooses the next action. Must return finite values in [-1, 1] (the harness checks).
  virtual Action act(const Observation& observation) = 0;
  /// The controller's current plan, if it has one.
  virtual PlanView plan_view() const { return {}; }

  /// The declared parameters with their current values.
  const Parameters& parameters() const { return parameters_; }
  Parameters& mutable_parameters() { return parameters_; }

 protected:
  Parameters parameters_;
};

}  // namespace offroad
