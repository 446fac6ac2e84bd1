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

#include "learning/driving_observation.h"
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
  /// What the observations contain (shared with the learned controllers, driving_observation.h).
  DrivingObservationConfig inputs;
};

/// Sizes of the observations a config produces.
ObservationLayout driving_layout(const DrivingEnvConfig& config);

/// One vehicle on routes drawn (seeded) from a shared route list; one World at a time, rebuilt when
/// the drawn route changes. The observations are DrivingObserver's (the same code the learned
/// controllers run); the depth frames come from a Renderer per thread that steps the env, since a
/// Renderer is bound to its thread.
class DrivingEnv : public Env {
 public:
  /// `grids` (may be null) shares the planners' terrain grids between envs.
  DrivingEnv(std::shared_ptr<const std::vector<DrivingRoute>> routes, const DrivingEnvConfig& config,
             std::shared_ptr<PlanningGridCache> grids = nullptr);
  ~DrivingEnv() override;
  ObservationLayout layout() const override { return layout_; }
  int action_size() const override { return 2; }
  EnvObservation reset(uint64_t seed) override;
  EnvStep step(const std::vector<float>& action) override;

  const World* world() const { return world_.get(); }
  int route_index() const { return route_index_; }
  const DrivingObserver& observer() const { return observer_; }

 private:
  EnvObservation observe();
  Renderer& renderer();

  std::shared_ptr<const std::vector<DrivingRoute>> routes_;
  DrivingEnvConfig config_;
  ObservationLayout layout_;
  bool teacher_, student_;
  DrivingObserver observer_;
  ObservationSpec world_spec_;  ///< what the World computes (the depth image is rendered here)
  std::unique_ptr<World> world_;
  int route_index_ = -1;
  double last_progress_ = 0.0;
  std::map<std::thread::id, std::unique_ptr<Renderer>> renderers_;
  std::map<std::thread::id, const mjModel*> renderer_models_;
};

/// num_envs DrivingEnvs on a ThreadedVecEnv over `pool` (which must outlive it).
std::unique_ptr<ThreadedVecEnv> make_driving_envs(std::shared_ptr<const std::vector<DrivingRoute>> routes,
                                                  const DrivingEnvConfig& config, int num_envs, ThreadPool* pool);

}  // namespace offroad::learning
