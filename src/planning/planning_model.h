// The planning model: a kinematic bicycle rolled out over the terrain, many samples at once.
//
// Every planner (MPPI, CEM, RL+MPPI, the sparse MPPI-s) scores control sequences with this one model
// and these cost terms, so their results differ only by the optimiser. The inner loop is written for
// speed: the terrain is pre-sampled into a grid at reset (height, gradient and obstacle distance per
// node, stored per cell so a bilinear lookup reads one cache line), states are structure-of-arrays
// float arrays advanced together one time step at a time in plain loops the compiler vectorises
// (branch-free: selects, no early exits), and nothing allocates or calls a virtual function there.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "offroad/controller.h"
#include "offroad/geometry.h"
#include "offroad/observation.h"
#include "offroad/parameters.h"
#include "offroad/terrain.h"

namespace offroad {

class CostToGo;

/// The terrain as the planners see it: nodes every `cell` metres over the heightmap's extent, each
/// holding the height, its gradient (central differences, so it is continuous across cells) and the
/// footprint distance to the nearest obstacle or ditch cell (ditches are impassable: the cells the
/// route generator's TraversabilityMap marks), capped at `distance_cap` (farther is "free").
///
/// The nodes are stored per cell as bilinear coefficients, so that the inner loop's lookup reads one
/// 64-byte cache line and does three multiply-adds per channel (see Cell).
class TerrainGrid {
 public:
  /// What one lookup returns.
  struct Sample {
    float height = 0, grad_x = 0, grad_y = 0, obstacle_distance = 0;
  };
  /// One cell between four nodes, as f(fx, fy) = a + b fx + c fy + d fx fy for the fractions fx, fy
  /// in [0, 1) across it. Each of a, b, c, d holds the four channels in the order kHeight, kGradX,
  /// kGradY, kDistance.
  struct alignas(64) Cell {
    float a[4], b[4], c[4], d[4];
  };
  enum Channel { kHeight = 0, kGradX = 1, kGradY = 2, kDistance = 3 };

  /// Samples `terrain`. The distance channel holds the footprint distance to the nearest obstacle or
  /// ditch cell and, with `steep_obstacles`, too-steep cell (TraversabilityMap's, default options).
  /// Throws InputError for an empty heightmap or a non-positive cell.
  void build(const Terrain& terrain, double cell, double distance_cap, bool steep_obstacles = false);

  /// Bilinear lookup; points outside the grid read its edge.
  Sample at(double x, double y) const;
  /// Bilinear obstacle distance only (the cheaper lookup used for the footprint's front and rear).
  float distance_at(float x, float y) const;
  bool contains(double x, double y) const { return x >= x0_ && x <= x_max_ && y >= y0_ && y <= y_max_; }

  int nx() const { return nx_; }
  int ny() const { return ny_; }
  float cell() const { return cell_; }
  float x0() const { return x0_; }
  float y0() const { return y0_; }
  float x_max() const { return x_max_; }
  float y_max() const { return y_max_; }
  float distance_cap() const { return distance_cap_; }

  /// Inner-loop access: (nx - 1) x (ny - 1) cells, row-major; cell (ix, iy) spans nodes ix..ix+1,
  /// iy..iy+1. Grid coordinates clamped to [0, nx - 1.001] x [0, ny - 1.001] always name a cell.
  const Cell* cells() const { return cells_.data(); }

 private:
  int nx_ = 0, ny_ = 0;
  float cell_ = 1, inv_cell_ = 1, x0_ = 0, y0_ = 0, x_max_ = 0, y_max_ = 0, distance_cap_ = 0;
  std::vector<Cell> cells_;
};

/// The weight of each cost term. Running terms are per second of rollout; the units say what the
/// weight multiplies.
struct CostWeights {
  double progress = 1.0;         ///< per second, per metre of distance to the target point
  double terminal = 3.0;         ///< per metre of distance to the target point at the horizon's end
  double path = 0.3;             ///< per second, per metre of lateral offset from the guidance line
  double speed = 0.4;            ///< per second, per (m/s)^2 of speed error
  double rollover = 30.0;        ///< per second, per (tip ratio)^2
  double rollover_limit = 2000;  ///< per second with the tip ratio beyond the limit
  double vertical = 0.05;        ///< per second, per (m/s^2)^2 of vertical acceleration
  double slope = 400.0;          ///< per second, per (grade beyond the maximum)^2
  double obstacle = 40.0;        ///< per second and footprint circle, at zero clearance (quadratic ramp)
  double collision = 3000.0;     ///< per second and footprint circle overlapping an obstacle or off the map
  double effort = 0.05;          ///< per second, per (steer^2 + throttle^2)
  double smoothness = 0.5;       ///< per step, per squared change of the commands
};

/// Everything the model needs besides the terrain.
struct ModelConfig {
  VehicleInfo vehicle;
  double dt = 0.1;                    ///< model time step, seconds
  double target_speed = 6.0;          ///< m/s
  double max_grade_deg = 22.0;        ///< grades along the heading beyond this are penalised
  double max_lateral_acceleration = 6.5;  ///< tyre grip, m/s^2 (measured on the MuJoCo vehicle: ~6.7)
  /// The drive torque is full up to (1 - this) * max_speed and falls linearly to zero at max_speed,
  /// as models/vehicle.xml's offroad_taper_fraction makes the MuJoCo vehicle's.
  double drive_taper_fraction = 0.3;
  double rollover_limit_ratio = 0.7;  ///< tip ratio beyond which the rollover limit term applies
  double body_half_width = 0.95;      ///< metres; the footprint is three circles of this radius + margin
  double body_half_length = 2.3;      ///< metres
  double obstacle_margin = 0.3;       ///< metres added to the circles' radius
  double obstacle_inflation = 2.0;    ///< metres of clearance over which the obstacle cost ramps to zero
  CostWeights weights;

  /// Declares the model's and costs' parameters (names "dt", "target_speed", "cost_*", ...).
  static void declare(Parameters& params, double default_dt, double default_target_speed);
  /// Reads them back.
  static ModelConfig from(const Parameters& params, const VehicleInfo& vehicle);
};

/// One state of the planning model.
struct ModelState {
  double x = 0, y = 0, yaw = 0;
  double speed = 0;       ///< m/s, never negative in the model
  double steer = 0;       ///< the steering actually applied, normalised to [-1, 1]
  double throttle = 0;    ///< the last throttle command (the smoothness term's reference)
};

/// The planning model's state for the vehicle in an observation (the model never reverses, so a
/// negative speed reads as 0).
ModelState model_state_from(const Observation& observation, const VehicleInfo& vehicle);

/// What a rollout is scored against in one plan: a target point ahead on the guidance, the guidance
/// line through the vehicle's projection, and the desired speed.
struct RolloutTarget {
  Vec2 target;
  Vec2 line_origin;
  Vec2 line_direction{1, 0};   ///< unit vector
  double target_speed = 6.0;
  /// If set, the progress and terminal terms read this field (the cost of the way left to its goal)
  /// instead of the distance to `target`, and the path term is off (its line would pull towards the
  /// straight way the field routes around).
  std::shared_ptr<const CostToGo> cost_to_go;
};

/// The per-term breakdown of a rollout's cost (same units as the total).
struct CostBreakdown {
  double progress = 0, terminal = 0, path = 0, speed = 0, rollover = 0, vertical = 0, slope = 0, obstacle = 0,
         effort = 0, smoothness = 0;
  double total() const {
    return progress + terminal + path + speed + rollover + vertical + slope + obstacle + effort + smoothness;
  }
};

class PlanningModel;

/// A batch of samples advanced together: the structure-of-arrays state and the running costs. One per
/// worker thread; reusing it across plans avoids allocation (arrays resize only when the count changes).
class RolloutBatch {
 public:
  /// Starts `count` samples at `start`.
  void start(const PlanningModel& model, const ModelState& start, const RolloutTarget& target, int count,
             bool record_terms = false);
  /// Advances every sample one step under the commands steer[k], throttle[k] (k < count) and adds the
  /// step's costs.
  void step(const float* steer, const float* throttle);
  /// Adds the terminal cost. Call once after the last step.
  void finish();

  int count() const { return count_; }
  const Eigen::ArrayXf& costs() const { return cost_; }
  /// Sample k's current state.
  ModelState state(int k) const;
  /// Sample k's cost terms so far (only if started with record_terms).
  CostBreakdown terms(int k) const;

 private:
  // Finds the cells under the centre and the front and rear footprint circles, then reads them:
  // gx_, gy_ and the three distances.
  void look_up_terrain();
  template <bool kRecord>
  void step_costs(const float* steer, const float* throttle);
  // to_go_[k]: sample k's distance to the target, or the cost-to-go field's value at it
  void distances_to_go();
  const PlanningModel* model_ = nullptr;
  int count_ = 0;
  bool record_ = false;
  // model constants for this batch, in float
  float dt_ = 0, alat_ = 0, inv_taper_ = 0, steer_step_ = 0, max_steer_ = 0, inv_wheelbase_ = 0, amax_ = 0, dmax_ = 0, vmax_ = 0, tip_ = 0;
  float tx_ = 0, ty_ = 0, lx_ = 0, ly_ = 0, ldx_ = 1, ldy_ = 0, vt_ = 0, max_grade_ = 0, roll_limit_ = 0;
  float radius_ = 0, circle_offset_ = 0, inv_inflation_ = 0;
  const CostToGo* cost_to_go_ = nullptr;  // RolloutTarget::cost_to_go, kept alive by the caller's target
  // state
  Eigen::ArrayXf x_, y_, c_, s_, v_, st_, grade_, prev_steer_, prev_throttle_, cost_;
  // terrain under the samples, the commanded curvature, and the lookups' cells and fractions
  Eigen::ArrayXf gx_, gy_, d_centre_, d_front_, d_rear_, kappa_, to_go_;
  Eigen::ArrayXf fx_centre_, fy_centre_, fx_front_, fy_front_, fx_rear_, fy_rear_;
  Eigen::ArrayXi cell_centre_, cell_front_, cell_rear_;
  // recorded terms: rows = terms in CostBreakdown order
  Eigen::ArrayXXf terms_;
};

/// The result of simulating one control sequence in detail.
struct Rollout {
  std::vector<ModelState> states;   ///< the start, then one state per control
  CostBreakdown cost;
};

/// The model: its configuration and the terrain grid it rolls out over.
class PlanningModel {
 public:
  PlanningModel(const ModelConfig& config, std::shared_ptr<const TerrainGrid> grid);
  const ModelConfig& config() const { return config_; }
  const TerrainGrid& grid() const { return *grid_; }
  std::shared_ptr<const TerrainGrid> shared_grid() const { return grid_; }

  /// Simulates one control sequence, recording states and the cost per term.
  Rollout simulate(const ModelState& start, const RolloutTarget& target, const std::vector<Action>& controls) const;

  /// Roll, pitch (positive nose-down, as VehicleState) and height of the chassis at a pose, from the
  /// grid's gradient at its centre.
  void attitude(double x, double y, double yaw, double* roll, double* pitch, double* height) const;

 private:
  ModelConfig config_;
  std::shared_ptr<const TerrainGrid> grid_;
};

}  // namespace offroad
