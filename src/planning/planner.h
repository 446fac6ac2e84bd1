// The planners' common interface and the sampling machinery they share.
//
// A Planner optimises a control sequence for the planning model (planning_model.h) from the current
// state towards a target on its guidance (the route's reference path or sparse waypoints) and returns
// the sequence, the predicted trajectory and waypoints along it for the PID tracker. Public plan()
// checks its input and calls the algorithm's protected optimise() (MPPI, CEM, ...), so every planner
// gets the same validation, warm start and output.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/random.h"
#include "core/thread_pool.h"
#include "offroad/error.h"
#include "offroad/geometry.h"
#include "offroad/parameters.h"
#include "offroad/terrain.h"
#include "planning/planning_model.h"

namespace offroad {

/// What a plan starts from and aims at.
struct PlanRequest {
  ModelState state;
  /// The path to follow, start to goal (world frame). Empty: straight towards the goal.
  std::vector<Vec2> guidance;
  Vec2 goal;
  /// Seconds since the episode started; the warm start shifts the previous solution by the elapsed
  /// model steps.
  double time = 0.0;
};

/// A planner's answer.
struct Plan {
  std::vector<Action> controls;         ///< one per model step of the horizon
  std::vector<ModelState> trajectory;   ///< predicted: the start, then one state per control
  std::vector<Vec2> waypoints;          ///< for the tracker: along the trajectory, world frame
  CostBreakdown cost;                   ///< of the returned controls
  RolloutTarget target;                 ///< what the plan was scored against
  long long model_steps = 0;            ///< model-step evaluations spent (samples x horizon x iterations)
};

/// The samples of the last iteration, for inspection and tests. Index t * count + k.
struct SampleSet {
  int count = 0, horizon = 0;
  std::vector<float> steer, throttle;
  std::vector<float> costs;
};

class Planner {
 public:
  virtual ~Planner();
  Planner(const Planner&) = delete;
  Planner& operator=(const Planner&) = delete;

  /// The planner's name, e.g. "mppi-d"; it prefixes error messages.
  const std::string& name() const { return name_; }
  const Parameters& parameters() const { return parameters_; }
  /// Configure before reset(); reset() reads and checks the values.
  Parameters& mutable_parameters() { return parameters_; }

  /// Starts an episode: reads the parameters (InputError if inconsistent), samples the terrain into
  /// the planning grid, seeds the planner's random stream and forgets the warm start.
  void reset(const Terrain& terrain, const VehicleInfo& vehicle, uint64_t seed);
  /// The same with a grid built elsewhere (several planners on one map share it).
  void reset(std::shared_ptr<const TerrainGrid> grid, const VehicleInfo& vehicle, uint64_t seed);

  /// Plans from request.state. Requires reset().
  Plan plan(const PlanRequest& request);

  /// Drops the warm start: the next plan starts from zero controls, as the first of an episode does
  /// (after a recovery manoeuvre the old solution describes a pose the vehicle has left).
  void forget_solution() { have_solution_ = false; }
  /// Model-step evaluations per plan (the declared budget, rounded down to whole samples).
  long long budget() const { return static_cast<long long>(samples_) * horizon_ * iterations_; }
  int samples() const { return samples_; }
  int horizon() const { return horizon_; }
  int iterations() const { return iterations_; }
  const PlanningModel& model() const { return *model_; }
  const SampleSet& last_samples() const { return last_samples_; }

  /// Builds the planning grid of a terrain with these parameters' cell and distance cap.
  static std::shared_ptr<const TerrainGrid> build_grid(const Terrain& terrain, const Parameters& params);
  /// The grid parameters of `params` as text: two planners with the same key can share one grid.
  static std::string grid_key(const Parameters& params);

 protected:
  /// Declares the parameters common to all planners; algorithms add their own in their constructor.
  struct Defaults {
    double dt = 0.1;
    int horizon = 45;
    int iterations = 1;
    long long budget = 400000;
    double target_speed = 6.0;
    double steer_sigma = 0.35;
    double throttle_sigma = 0.35;
    double waypoint_spacing = 2.5;
    bool cost_to_go = false;   ///< progress by a cost-to-go field (the sparse planner's default)
  };
  Planner(std::string name, const Defaults& defaults);

  /// Reads the algorithm's own parameters at reset(); throw InputError (via input_error) if bad.
  virtual void configure_algorithm(const Parameters& params) {}
  /// Improves nominal() for the request; called by plan() after the warm start.
  virtual void optimise(const PlanRequest& request, const ModelState& start, const RolloutTarget& target) = 0;
  /// Whether the algorithm can work with `samples` samples per iteration (at least 2 by default).
  virtual int minimum_samples() const { return 2; }
  /// Turns the optimised trajectory into waypoints; the default resamples it every waypoint_spacing.
  virtual std::vector<Vec2> make_waypoints(const PlanRequest& request, const Rollout& rollout) const;

  /// The current solution: steer and throttle per step, each horizon() long.
  std::vector<float>& nominal_steer() { return nominal_steer_; }
  std::vector<float>& nominal_throttle() { return nominal_throttle_; }
  double steer_sigma() const { return steer_sigma_; }
  double throttle_sigma() const { return throttle_sigma_; }
  double waypoint_spacing() const { return waypoint_spacing_; }

  /// Turns one chunk's noise into its samples, in place: on entry steer/throttle[t * stride + k], for k
  /// in [0, n) (the chunk's own columns; `first` is the index of its first sample among all), hold the
  /// chunk's noise from fill_noise(); the callback overwrites them with the controls. `rng` is the
  /// chunk's random stream after that noise, for algorithms that need more.
  using FillChunk = std::function<void(int first, int n, float* steer, float* throttle, size_t stride, Rng& rng)>;
  /// Samples `count` control sequences through `fill` and scores them, in fixed chunks spread over the
  /// threads; the result depends on the seed only, never on the thread count. Results in last_samples().
  const SampleSet& sample_and_evaluate(int count, const ModelState& start, const RolloutTarget& target,
                                       const FillChunk& fill);
  /// Standard normal deviates from `rng`, two per 64-bit draw: out_a[k] and out_b[k] for k in [0, n)
  /// are the two (independent) halves of one Box-Muller pair. Vectorised, no allocation.
  static void fill_normal_pairs(Rng& rng, int n, float* out_a, float* out_b);
  /// One chunk's noise, `n` samples: horizon() rows (stride apart) of standard normals for the steering
  /// and for the throttle, each sample's channel correlated in time as AR(1) with coefficient
  /// "noise_correlation" (unit variance kept).
  void fill_noise(Rng& rng, int n, float* steer, float* throttle, size_t stride) const;

  /// An InputError naming this planner and the parameter.
  InputError input_error(const std::string& parameter, const std::string& what) const;

  Parameters parameters_;

 private:
  RolloutTarget make_target(const PlanRequest& request, const Polyline& guidance, const Vec2& position);
  void warm_start(double time);

  std::string name_;
  std::shared_ptr<PlanningModel> model_;
  Rng rng_;
  std::unique_ptr<ThreadPool> pool_;
  std::vector<RolloutBatch> batches_;   // one per worker
  int threads_ = 1, samples_ = 0, horizon_ = 0, iterations_ = 1;
  double steer_sigma_ = 0, throttle_sigma_ = 0, noise_correlation_ = 0, waypoint_spacing_ = 0, lookahead_ = 0;
  bool use_cost_to_go_ = false;
  std::shared_ptr<const CostToGo> cost_to_go_;  // of the last request's goal
  std::vector<float> nominal_steer_, nominal_throttle_;
  bool have_solution_ = false;
  double solution_time_ = 0;
  double progress_ = 0;   // arc length along the guidance, so projections do not jump back
  size_t guidance_size_ = 0;
  Vec2 guidance_front_, guidance_back_;
  SampleSet last_samples_;
};

/// Points every `spacing` metres of arc length along `points`, starting with the first and ending with
/// the last.
std::vector<Vec2> resample_by_arc_length(const std::vector<Vec2>& points, double spacing);

}  // namespace offroad
