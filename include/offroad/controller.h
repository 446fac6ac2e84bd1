// The controller interface: everything the harness drives, built-in or loaded from a plugin.
#pragma once

#include <cstdint>
#include <memory>
#include <stdexcept>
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

/// Thrown by Controller::act when the controller's decide() returned a NaN or infinite component.
/// The episode ends as controller_error with what() as its detail; the run goes on.
struct NonFiniteAction : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// `action` with each component clamped to [-1, 1], the range World::step accepts. The one
/// definition of the action range: Controller::act applies it to every controller's decision, and
/// the training env to a policy's raw output. A non-finite component is left as it is (the caller
/// decides whether that is an error).
Action clamp_action(const Action& action);

/// A driving controller. The harness creates one per episode thread, calls reset() at the start of
/// each episode and act() once per control step; act() is timed as the time per decision.
///
/// A controller implements decide(); the harness calls act(), which holds the action contract in
/// one place for built-in and plugin controllers alike, so no caller re-checks or re-clamps.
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
  /// The next action: decide()'s, each component clamped to [-1, 1] (clamp_action). It is what the
  /// World applies, the episode's observers (videos) are shown and the next observation's
  /// previous_action holds. Throws NonFiniteAction when decide() returned a NaN or infinite
  /// component; exceptions from decide() pass through unchanged.
  Action act(const Observation& observation);
  /// The controller's current plan, if it has one.
  virtual PlanView plan_view() const { return {}; }

  /// The declared parameters with their current values.
  const Parameters& parameters() const { return parameters_; }
  /// For declaring parameters (in the constructor) and configuring them (the registry applies a
  /// run's --config between construction and reset()).
  Parameters& mutable_parameters() { return parameters_; }

 protected:
  /// Chooses the next action. Components outside [-1, 1] are clamped by act(); a non-finite one
  /// ends the episode as controller_error.
  virtual Action decide(const Observation& observation) = 0;

 private:
  Parameters parameters_;
};

}  // namespace offroad
