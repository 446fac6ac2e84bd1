// One driving env as the Python package's Env wraps it: the C++ training env (learning::DrivingEnv)
// on a suite's routes, its observation cut to the chosen kind (env_spec.h), what the episode has done
// so far (the Gymnasium info) and a rendered RGB view. No Python here: module.cc binds it.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "python/env_spec.h"
#include "render/renderer.h"

namespace offroad::python {

/// The Gymnasium info of an episode after reset() or step().
struct EnvInfo {
  std::string route;           ///< the route's id
  std::string outcome;         ///< outcome_name: "none" while running, then success, timeout, rollover, ...
  double completion = 0.0;     ///< as the harness records it (World::completion, docs/metrics.md)
  double progress_m = 0.0;     ///< arc length along the reference path now
  double time_s = 0.0;
  int collisions = 0;
  std::vector<Vec2> waypoints;  ///< world frame: the dense guidance (teacher, state) or the sparse waypoints (student)
};

class GymEnv {
 public:
  /// An env on `suite`'s route `route` (empty: a route drawn per episode from all of them).
  GymEnv(const std::string& suite, const std::string& route, ObservationKind kind);
  ~GymEnv();

  ObservationKind kind() const { return kind_; }
  /// The observation parts' sizes; vector_size is the kind's.
  rl::ObservationLayout layout() const;
  /// Starts an episode; the seed fixes all its randomness (as DrivingEnv::reset).
  rl::EnvObservation reset(uint64_t seed);
  /// One control step (the action is clamped to [-1, 1] by the env). Throws InputError before a
  /// reset or after the episode ended.
  rl::EnvStep step(float steer, float throttle);
  EnvInfo info() const;
  /// The chase camera's view (or "onboard", "top") as an RGB image, width x height, 8 bits.
  cv::Mat render(int width, int height, const std::string& camera);

 private:
  void cut(rl::EnvObservation& observation) const;

  ObservationKind kind_;
  learning::DrivingEnvConfig config_;
  int vector_size_ = 0;
  learning::DrivingEnv env_;
  bool running_ = false;
  std::unique_ptr<Renderer> renderer_;
  uint64_t renderer_world_ = 0;
  int renderer_width_ = 0, renderer_height_ = 0;
};

}  // namespace offroad::python
