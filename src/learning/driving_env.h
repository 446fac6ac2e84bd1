// The driving task as an Env for the learners: a World on a route, a shaped reward, and the two
// observations METHOD.md defines - the privileged teacher's and the camera student's.
//
// Reward per control step (coefficients in DrivingRewardConfig, documented in docs/learning.md):
//   progress_coef * (progress_t - progress_{t-1})        metres along the reference path
// + speed_coef * clamp(speed, 0, target_speed) / target_speed
// - collision_coef * new obstacle contacts
// - smoothness_coef * |a_t - a_{t-1}|^2
// + success_bonus                                        on success (terminated)
// - failure_penalty                                      on rollover / damage / out_of_bounds / sim_unstable (terminated)
// - timeout_penalty                                      on timeout / stuck (truncated: bootstrapped)
#pragma once

#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "learning/vec_env.h"
#include "offroad/scenario.h"
#include "offroad/terrain.h"
#include "scenario/route_generator.h"
#include "sim/world.h"

namespace offroad {
class Renderer;
}

namespace offroad::learning {

/// A route and its (shared, read-only) terrain.
struct DrivingRoute {
  Route route;
  std::shared_ptr<const Terrain> terrain;
};

/// The routes of a suite, with each distinct terrain generated once.
std::vector<DrivingRoute> routes_from_suite(const Suite& suite);
/// `count` random routes (random_route) on `terrain_count` terrains of `preset` (seeds derived from
/// `seed`); throws InputError if a terrain yields no route.
std::vector<DrivingRoute> random_routes(const std::string& preset, int count, int terrain_count,
                                        const RouteOptions& options, uint64_t seed);

struct DrivingRewardConfig {
  double progress_coef = 0.2;
  double speed_coef = 0.01;
  double target_speed = 8.0;
  double collision_coef = 1.0;
  double smoothness_coef = 0.05;
  double success_bonus = 5.0;
  double failure_penalty = 5.0;
  double timeout_penalty = 2.0;
};

/// Which observation is the env's main (vector + image) observation.
enum class DrivingObservationKind { teacher, student };

struct DrivingEnvConfig {
  DrivingObservationKind observation = DrivingObservationKind::teacher;
  /// Also provide the teacher observation as the privileged part (for filling a teacher buffer).
  bool privileged_teacher = false;
  DrivingRewardConfig reward;
  WorldOptions world;
  // teacher: dense waypoints (the reference path for now; MPPI-d's later) and the height patch
  int dense_points = 10;
  double dense_spacing_m = 3.0;
  int height_patch_size = 15;
  double height_patch_resolution_m = 1.0;
  // student: stacked depth frames and sparse waypoints
  int camera_size = 64;
  int frame_stack = 2;
  double max_depth_m = 30.0;
  int sparse_points = 2;
  double sparse_spacing_m = 40.0;
};

/// Sizes of the observations a config produces.
ObservationLayout driving_layout(const DrivingEnvConfig& config);
/// Values in the teacher vector: proprioception + 2 per dense point + goal (3) + the height patch.
int teacher_observation_size(const DrivingEnvConfig& config);
/// Values in the student vector: proprioception + 2 per sparse waypoint.
int student_vector_size(const DrivingEnvConfig& config);

/// One vehicle on routes drawn (seeded) from a shared route list; one World at a time, rebuilt when
/// the drawn route changes. Renders (student observation) with one Renderer per thread that steps
/// it, since a Renderer is bound to its thread.
class DrivingEnv : public Env {
 public:
  DrivingEnv(std::shared_ptr<const std::vector<DrivingRoute>> routes, const DrivingEnvConfig& config);
  ~DrivingEnv() override;
  ObservationLayout layout() const override { return layout_; }
  int action_size() const override { return 2; }
  EnvObservation reset(uint64_t seed) override;
  EnvStep step(const std::vector<float>& action) override;

  const World* world() const { return world_.get(); }
  int route_index() const { return route_index_; }

 private:
  EnvObservation observe(bool first);
  std::vector<float> proprioception(const Observation& obs) const;
  std::vector<float> teacher_vector(const Observation& obs) const;
  std::vector<float> student_vector(const Observation& obs) const;
  std::vector<float> depth_stack(bool first);

  std::shared_ptr<const std::vector<DrivingRoute>> routes_;
  DrivingEnvConfig config_;
  ObservationLayout layout_;
  ObservationSpec spec_;
  std::unique_ptr<World> world_;
  int route_index_ = -1;
  std::vector<double> sparse_arc_;  ///< arc lengths of the sparse waypoints of the current route
  std::vector<Vec2> sparse_points_;
  double last_progress_ = 0.0;
  std::vector<float> frames_;       ///< frame_stack depth frames, oldest first
  std::map<std::thread::id, std::unique_ptr<Renderer>> renderers_;
  std::map<std::thread::id, const mjModel*> renderer_models_;
};

/// num_envs DrivingEnvs on a ThreadedVecEnv over `pool` (which must outlive it).
std::unique_ptr<ThreadedVecEnv> make_driving_envs(std::shared_ptr<const std::vector<DrivingRoute>> routes,
                                                  const DrivingEnvConfig& config, int num_envs, ThreadPool* pool);

}  // namespace offroad::learning
