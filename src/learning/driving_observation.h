// The teacher's and the student's observation vectors, assembled in one place for training
// (DrivingEnv) and for testing (the learned controllers), so the two cannot drift apart.
//
// Both start from an offroad::Observation - what the episode core's observation stage produces for
// an evaluated controller and for the env alike (episode/observation_stage.h) - plus the guidance
// the planners give:
//  - teacher (privileged): proprioception, `dense_points` points `dense_spacing_m` apart along the
//    dense guidance (MPPI-d's waypoints, or the route's reference path, see DenseSource), the goal's
//    direction and distance, and the exact height patch;
//  - student: proprioception, the next `sparse_points` sparse waypoints (MPPI-s's, or every
//    `sparse_spacing_m` along the reference path, see SparseSource) in the body frame, and a stack of
//    `frame_stack` onboard depth images.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/json_reader.h"
#include "rl/vec_env.h"
#include "offroad/controller.h"
#include "offroad/observation.h"
#include "control/pid_tracker.h"
#include "planning/mppi.h"
#include "planning/sparse_planner.h"

namespace offroad::learning {

/// Where the teacher's dense waypoints come from.
enum class DenseSource {
  /// The route's reference path ahead of the vehicle (free; an ablation of the dense guidance).
  reference,
  /// MPPI-d's waypoints (replanned every dense_replan_period_s), continued along the reference path
  /// beyond the end of the plan - the paper's dense guidance.
  mppi,
};
/// Where the student's sparse waypoints come from.
enum class SparseSource {
  reference,  ///< every sparse_spacing_m of arc length along the reference path, ending at the goal
  mppi,       ///< MPPI-s's waypoints (replanned every sparse_replan_period_s or when strayed from)
};

/// What the teacher's policy adds its output to.
enum class TeacherBase {
  none,  ///< the policy's output is the action (the paper's teacher)
  /// The PID tracker's action on the dense guidance (what mppi-d+pid would do) is appended to the
  /// teacher vector, and the policy's mean is that action plus the network's output: a residual
  /// policy (Silver et al. 2018; Johannink et al. 2019). Departure from the paper, see docs/learning.md.
  pid,
};

/// What the student perceives the terrain with.
enum class StudentSensor {
  depth,         ///< the onboard depth camera (the paper's student)
  /// The teacher's exact local height patch instead of the camera (no image): an ablation that
  /// separates "what the student sees" from "how it learns" (docs/learning.md, "Student sensor").
  height_patch,
};

/// Which waypoints the student follows.
enum class StudentGuidance {
  sparse,  ///< the next sparse_points MPPI-s waypoints (the paper's student)
  /// The teacher's dense MPPI-d points in place of the sparse waypoints: an ablation, the control
  /// that says how much of the gap to the teacher is the planning MPPI-d does for it.
  dense,
};

/// Everything that shapes the two observations. Stored in every checkpoint, so a controller
/// rebuilds exactly what the policy was trained on.
struct DrivingObservationConfig {
  int dense_points = 10;
  double dense_spacing_m = 3.0;
  DenseSource dense_source = DenseSource::mppi;
  TeacherBase teacher_base = TeacherBase::none;
  /// What the student's policy adds its output to: none (the paper's student) or pid - the PID
  /// tracker's action on the sparse waypoints (what mppi-s+pid does) appended to the student vector
  /// and added to the policy's mean, as teacher_base does for the teacher. An ablation (docs/learning.md,
  /// "Residual student"): `offroad train <student method> --student-base pid`.
  TeacherBase student_base = TeacherBase::none;
  StudentSensor student_sensor = StudentSensor::depth;
  StudentGuidance student_guidance = StudentGuidance::sparse;
  /// MPPI-d model steps per plan. Departure from the paper: training plans at the real-time budget
  /// (1/16 of the default), since the full budget holds the teacher to ~180 env steps/s on two cores
  /// against ~720 (docs/learning.md); the `teacher` controller plans at the full budget at test time.
  long long dense_budget = 25000;
  double dense_replan_period_s = 0.2;
  int height_patch_size = 15;
  double height_patch_resolution_m = 1.0;
  int camera_size = 64;
  int frame_stack = 2;
  double max_depth_m = 30.0;
  int sparse_points = 2;
  double sparse_spacing_m = 40.0;
  SparseSource sparse_source = SparseSource::mppi;
  long long sparse_budget = 120LL * 2048;  ///< MPPI-s model steps per plan (sparse_source mppi)
  double sparse_replan_period_s = 10.0;
  double sparse_deviation_m = 8.0;
  /// Replans forced by straying from the waypoints come at most this often: a student that drives
  /// off would otherwise replan MPPI-s at every step.
  double sparse_min_replan_interval_s = 2.0;
};
nlohmann::json to_json(const DrivingObservationConfig& config);
/// Throws InputError naming the field.
DrivingObservationConfig driving_observation_config_from_json(const JsonField& field);
/// Throws InputError if a size or spacing is not positive.
void validate(const DrivingObservationConfig& config);

/// Values in the teacher vector: proprioception + 2 per dense point + goal (3) + the height patch
/// (+ the base action's 2 with teacher_base pid, last).
int teacher_observation_size(const DrivingObservationConfig& config);
/// Where the base action sits in the teacher vector (teacher_base pid), else -1.
int teacher_base_offset(const DrivingObservationConfig& config);
/// Values in the student vector: proprioception + 2 per sparse waypoint (2 per dense point with
/// student_guidance dense) (+ the height patch with
/// student_sensor height_patch) (+ the base action's 2 with student_base pid, last).
int student_vector_size(const DrivingObservationConfig& config);
/// Where the base action sits in the student vector (student_base pid), else -1.
int student_base_offset(const DrivingObservationConfig& config);
/// The student image: frame_stack x camera_size x camera_size.
rl::ObservationLayout student_layout(const DrivingObservationConfig& config);
rl::ObservationLayout teacher_layout(const DrivingObservationConfig& config);

/// The proprioception part of both vectors (8 values).
std::vector<float> proprioception_features(const Observation& observation);
/// The teacher vector for one state: proprioception, `dense_points` (world frame, config.dense_points
/// of them, dense_spacing_m apart ahead of the vehicle), the goal, and observation.height_patch (which
/// must have config.height_patch_size^2 samples). DrivingObserver and the teacher's rollout prior in
/// RL+MPPI (teacher_prior.h) both call it. `base` is the base action (required with teacher_base pid).
std::vector<float> teacher_features(const DrivingObservationConfig& config, const Observation& observation,
                                    const std::vector<Vec2>& dense_points, Vec2 goal, const Action* base = nullptr);

/// Planning grids shared by every observer on the same terrain (building one samples the whole map).
/// Thread-safe.
class PlanningGridCache {
 public:
  std::shared_ptr<const TerrainGrid> get(const Terrain& terrain, const Parameters& planner_parameters);

 private:
  std::mutex mutex_;
  std::map<std::pair<const Terrain*, std::string>, std::shared_ptr<const TerrainGrid>> grids_;
};

/// One vehicle's observation state over an episode: the planners that guide it, the depth-frame
/// stack and the progress along the route. reset() per episode, then assemble once per control step.
class DrivingObserver {
 public:
  /// `teacher` / `student`: which vectors assemble() will produce. `grids` may be null (each reset
  /// then builds its own grid).
  DrivingObserver(const DrivingObservationConfig& config, bool teacher, bool student,
                  std::shared_ptr<PlanningGridCache> grids = nullptr);

  /// What the Observation passed to assemble() must contain (height patch, depth).
  ObservationSpec spec() const;
  /// Starts an episode (the context's route and terrain must outlive it).
  void reset(const EpisodeContext& context);

  /// The teacher vector, the student vector and image (whichever were asked for) for one control
  /// step. The first call after reset() fills the frame stack with copies of the first frame.
  struct Assembled {
    std::vector<float> teacher;
    std::vector<float> student;
    std::vector<float> image;
  };
  Assembled assemble(const Observation& observation);

  /// Forgets MPPI-d's plan and warm start, so the next assemble() replans from scratch (after the
  /// teacher controller's stuck recovery moved the vehicle).
  void restart_dense_plan();

  /// The current guidance (world frame), for plan views and tests.
  const std::vector<Vec2>& dense_guidance() const { return dense_path_; }
  const std::vector<Vec2>& sparse_waypoints() const { return sparse_waypoints_; }
  const DrivingObservationConfig& config() const { return config_; }

 private:
  void update_dense(const Observation& observation);
  void update_sparse(const Observation& observation);
  std::vector<float> teacher_vector(const Observation& observation);
  /// The dense guidance's points ahead of the vehicle now (replanning MPPI-d when due).
  std::vector<Vec2> dense_points_now(const Observation& observation);
  /// The student vector's tail: the height patch (student_sensor) and the base action (student_base).
  void append_student_extras(const Observation& observation, std::vector<float>& v);
  std::vector<Vec2> dense_now_;
  bool dense_now_valid_ = false;
  std::vector<float> student_vector(const Observation& observation);
  void push_depth(const Image& depth);

  DrivingObservationConfig config_;
  bool teacher_, student_;
  std::shared_ptr<PlanningGridCache> grids_;
  const Route* route_ = nullptr;
  VehicleInfo vehicle_;
  Polyline reference_;
  double reference_progress_ = 0.0;
  std::unique_ptr<MppiPlanner> dense_planner_;
  PidTracker tracker_;             ///< teacher_base pid: follows the dense guidance
  double tracker_speed_ = -1.0;    ///< the plan's speed about a second ahead (-1: the tracker's own)
  PidTracker student_tracker_;     ///< student_base pid: follows the sparse waypoints at its cruise speed
  std::unique_ptr<SparsePlanner> sparse_planner_;
  bool have_dense_ = false, have_sparse_ = false, first_frame_ = true;
  double dense_time_ = 0.0, sparse_time_ = 0.0;
  std::vector<Vec2> dense_path_;
  Polyline dense_polyline_;
  double dense_progress_ = 0.0;
  std::vector<Vec2> sparse_waypoints_;
  std::vector<float> frames_;  ///< frame_stack depth frames, oldest first
};

}  // namespace offroad::learning
