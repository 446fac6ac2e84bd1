#include "python/gym_env.h"

#include <opencv2/imgproc.hpp>

#include "harness/episode.h"
#include "offroad/error.h"
#include "sim/outcomes.h"

namespace offroad::python {

GymEnv::GymEnv(const std::string& suite, const std::string& route, ObservationKind kind)
    : kind_(kind),
      config_(driving_env_config(kind)),
      vector_size_(observation_vector_size(kind, config_)),
      env_(env_routes(suite, route), config_) {}

GymEnv::~GymEnv() = default;

rl::ObservationLayout GymEnv::layout() const {
  rl::ObservationLayout layout = env_.layout();
  layout.vector_size = vector_size_;
  return layout;
}

void GymEnv::cut(rl::EnvObservation& observation) const {
  // the state is the teacher vector's prefix: shrinking keeps the buffer, nothing is copied
  if (kind_ == ObservationKind::state) observation.vector.resize(vector_size_);
}

rl::EnvObservation GymEnv::reset(uint64_t seed) {
  rl::EnvObservation observation = env_.reset(seed);
  running_ = true;
  cut(observation);
  return observation;
}

rl::EnvStep GymEnv::step(float steer, float throttle) {
  if (!running_)
    throw InputError(env_.world() ? "step() after the episode ended: call reset() first" : "step() before reset()");
  rl::EnvStep step = env_.step({steer, throttle});
  running_ = !step.terminated && !step.truncated;
  cut(step.observation);
  return step;
}

EnvInfo GymEnv::info() const {
  EnvInfo info;
  const World* world = env_.world();
  if (!world) return info;
  info.route = world->route().id;
  info.outcome = outcome_name(world->outcome());
  info.completion = world->completion();
  info.progress_m = world->progress();
  info.time_s = world->time();
  info.collisions = world->collisions();
  info.waypoints = kind_ == ObservationKind::student ? env_.observer().sparse_waypoints()
                                                     : env_.observer().dense_guidance();
  if (info.waypoints.empty() && world->route().reference_path.size() >= 2) {
    // guidance from the reference path (the state's): its points ahead, as the vector holds them
    const Polyline reference(world->route().reference_path);
    info.waypoints = reference.resample(world->progress(), config_.inputs.dense_spacing_m, config_.inputs.dense_points);
  }
  return info;
}

cv::Mat GymEnv::render(int width, int height, const std::string& camera) {
  const World* world = env_.world();
  if (!world) throw InputError("render() before reset()");
  if (width < 16 || height < 16 || width > 4096 || height > 4096)
    throw InputError("render(): width and height must be in 16..4096, got " + std::to_string(width) + " x " +
                     std::to_string(height));
  if (camera != "chase" && camera != "onboard" && camera != "top")
    throw InputError("render(): camera \"" + camera + "\": expected chase, onboard or top");
  if (!renderer_ || renderer_world_ != world->serial() || width > renderer_width_ || height > renderer_height_) {
    renderer_.reset();
    renderer_ = std::make_unique<Renderer>(world->model(), width, height);
    renderer_world_ = world->serial();
    renderer_width_ = width;
    renderer_height_ = height;
  }
  cv::Mat bgr = renderer_->frame(world->data(), width, height, camera);
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

}  // namespace offroad::python
