#include "learning/driving_observation.h"

#include <algorithm>
#include <cmath>

#include "core/random.h"
#include "offroad/error.h"
#include "planning/planner.h"

namespace offroad::learning {

namespace {

constexpr int kProprioception = 8;

float clampf(double x, double limit) { return static_cast<float>(std::clamp(x, -limit, limit)); }

const char* dense_name(DenseSource s) { return s == DenseSource::mppi ? "mppi" : "reference"; }
const char* sparse_name(SparseSource s) { return s == SparseSource::mppi ? "mppi" : "reference"; }
const char* base_name(TeacherBase b) { return b == TeacherBase::pid ? "pid" : "none"; }

// The path beyond `points`' end continued along `reference` from the end's projection, so a short
// plan (a slow vehicle's) still gives waypoints as far ahead as the observation reaches.
std::vector<Vec2> continue_along(std::vector<Vec2> points, const Polyline& reference, double spacing) {
  if (points.empty() || reference.empty()) return points;
  const double s_end = reference.project(points.back());
  for (double s = s_end + spacing; s < reference.length(); s += spacing) points.push_back(reference.point_at(s));
  points.push_back(reference.points().back());
  return points;
}

}  // namespace

nlohmann::json to_json(const DrivingObservationConfig& c) {
  return {{"dense_points", c.dense_points},
          {"dense_spacing_m", c.dense_spacing_m},
          {"dense_source", dense_name(c.dense_source)},
          {"teacher_base", base_name(c.teacher_base)},
          {"student_base", base_name(c.student_base)},
          {"student_sensor", c.student_sensor == StudentSensor::depth ? "depth" : "height_patch"},
          {"student_guidance", c.student_guidance == StudentGuidance::sparse ? "sparse" : "dense"},
          {"dense_budget", c.dense_budget},
          {"dense_replan_period_s", c.dense_replan_period_s},
          {"height_patch_size", c.height_patch_size},
          {"height_patch_resolution_m", c.height_patch_resolution_m},
          {"camera_size", c.camera_size},
          {"frame_stack", c.frame_stack},
          {"max_depth_m", c.max_depth_m},
          {"sparse_points", c.sparse_points},
          {"sparse_spacing_m", c.sparse_spacing_m},
          {"sparse_source", sparse_name(c.sparse_source)},
          {"sparse_budget", c.sparse_budget},
          {"sparse_replan_period_s", c.sparse_replan_period_s},
          {"sparse_deviation_m", c.sparse_deviation_m},
          {"sparse_min_replan_interval_s", c.sparse_min_replan_interval_s}};
}

DrivingObservationConfig driving_observation_config_from_json(const JsonField& f) {
  f.expect_only({"dense_points", "dense_spacing_m", "dense_source", "teacher_base", "student_base", "student_sensor", "student_guidance", "dense_budget", "dense_replan_period_s",
                 "height_patch_size", "height_patch_resolution_m", "camera_size", "frame_stack", "max_depth_m",
                 "sparse_points", "sparse_spacing_m", "sparse_source", "sparse_budget", "sparse_replan_period_s",
                 "sparse_deviation_m", "sparse_min_replan_interval_s"});
  DrivingObservationConfig c;
  c.dense_points = static_cast<int>(f.integer_or("dense_points", c.dense_points, 1, 1000));
  c.dense_spacing_m = f.number_or("dense_spacing_m", c.dense_spacing_m, 0.01, 1000.0);
  const std::string dense = f.string_or("dense_source", dense_name(c.dense_source));
  if (dense != "mppi" && dense != "reference") f["dense_source"].fail("must be \"mppi\" or \"reference\"");
  c.dense_source = dense == "mppi" ? DenseSource::mppi : DenseSource::reference;
  // absent in checkpoints written before it existed: those teachers have no base
  const std::string base = f.string_or("teacher_base", base_name(c.teacher_base));
  if (base != "none" && base != "pid") f["teacher_base"].fail("must be \"none\" or \"pid\"");
  c.teacher_base = base == "pid" ? TeacherBase::pid : TeacherBase::none;
  const std::string student_base = f.string_or("student_base", base_name(c.student_base));
  if (student_base != "none" && student_base != "pid") f["student_base"].fail("must be \"none\" or \"pid\"");
  c.student_base = student_base == "pid" ? TeacherBase::pid : TeacherBase::none;
  const std::string sensor = f.string_or("student_sensor", "depth");
  if (sensor != "depth" && sensor != "height_patch") f["student_sensor"].fail("must be \"depth\" or \"height_patch\"");
  c.student_sensor = sensor == "depth" ? StudentSensor::depth : StudentSensor::height_patch;
  const std::string guidance = f.string_or("student_guidance", "sparse");
  if (guidance != "sparse" && guidance != "dense") f["student_guidance"].fail("must be \"sparse\" or \"dense\"");
  c.student_guidance = guidance == "sparse" ? StudentGuidance::sparse : StudentGuidance::dense;
  c.dense_budget = f.integer_or("dense_budget", c.dense_budget, 1, 1LL << 40);
  c.dense_replan_period_s = f.number_or("dense_replan_period_s", c.dense_replan_period_s, 0.01, 60.0);
  c.height_patch_size = static_cast<int>(f.integer_or("height_patch_size", c.height_patch_size, 1, 1000));
  c.height_patch_resolution_m = f.number_or("height_patch_resolution_m", c.height_patch_resolution_m, 0.01, 100.0);
  c.camera_size = static_cast<int>(f.integer_or("camera_size", c.camera_size, 8, 1024));
  c.frame_stack = static_cast<int>(f.integer_or("frame_stack", c.frame_stack, 1, 64));
  c.max_depth_m = f.number_or("max_depth_m", c.max_depth_m, 0.01, 10000.0);
  c.sparse_points = static_cast<int>(f.integer_or("sparse_points", c.sparse_points, 1, 100));
  c.sparse_spacing_m = f.number_or("sparse_spacing_m", c.sparse_spacing_m, 0.01, 10000.0);
  const std::string sparse = f.string_or("sparse_source", sparse_name(c.sparse_source));
  if (sparse != "mppi" && sparse != "reference") f["sparse_source"].fail("must be \"mppi\" or \"reference\"");
  c.sparse_source = sparse == "mppi" ? SparseSource::mppi : SparseSource::reference;
  c.sparse_budget = f.integer_or("sparse_budget", c.sparse_budget, 1, 1LL << 40);
  c.sparse_replan_period_s = f.number_or("sparse_replan_period_s", c.sparse_replan_period_s, 0.1, 1000.0);
  c.sparse_deviation_m = f.number_or("sparse_deviation_m", c.sparse_deviation_m, 0.5, 1000.0);
  c.sparse_min_replan_interval_s =
      f.number_or("sparse_min_replan_interval_s", c.sparse_min_replan_interval_s, 0.0, 1000.0);
  return c;
}

void validate(const DrivingObservationConfig& c) {
  if (c.dense_points < 1 || c.sparse_points < 1 || c.height_patch_size < 1 || c.camera_size < 8 ||
      c.frame_stack < 1 || !(c.sparse_spacing_m > 0) || !(c.dense_spacing_m > 0) || !(c.max_depth_m > 0) ||
      !(c.height_patch_resolution_m > 0) || !(c.dense_replan_period_s > 0) || !(c.sparse_replan_period_s > 0))
    throw InputError("driving observation: sizes, spacings and periods must be positive (camera_size >= 8)");
}

int teacher_observation_size(const DrivingObservationConfig& c) {
  return kProprioception + 2 * c.dense_points + 3 + c.height_patch_size * c.height_patch_size +
         (c.teacher_base == TeacherBase::pid ? 2 : 0);
}
int teacher_base_offset(const DrivingObservationConfig& c) {
  return c.teacher_base == TeacherBase::pid ? teacher_observation_size(c) - 2 : -1;
}
int student_vector_size(const DrivingObservationConfig& c) {
  return kProprioception + 2 * (c.student_guidance == StudentGuidance::dense ? c.dense_points : c.sparse_points) +
         (c.student_sensor == StudentSensor::height_patch ? c.height_patch_size * c.height_patch_size : 0) +
         (c.student_base == TeacherBase::pid ? 2 : 0);
}
int student_base_offset(const DrivingObservationConfig& c) {
  return c.student_base == TeacherBase::pid ? student_vector_size(c) - 2 : -1;
}

rl::ObservationLayout student_layout(const DrivingObservationConfig& c) {
  rl::ObservationLayout layout;
  layout.vector_size = student_vector_size(c);
  if (c.student_sensor == StudentSensor::depth) {
    layout.image_channels = c.frame_stack;
    layout.image_height = layout.image_width = c.camera_size;
  }
  return layout;
}

rl::ObservationLayout teacher_layout(const DrivingObservationConfig& c) {
  rl::ObservationLayout layout;
  layout.vector_size = teacher_observation_size(c);
  return layout;
}

std::shared_ptr<const TerrainGrid> PlanningGridCache::get(const Terrain& terrain, const Parameters& params) {
  const std::string key = Planner::grid_key(params);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = grids_.find({&terrain, key});
    if (it != grids_.end()) return it->second;
  }
  // built outside the lock so other terrains' lookups do not wait; a rare duplicate build is harmless
  std::shared_ptr<const TerrainGrid> grid = Planner::build_grid(terrain, params);
  std::lock_guard<std::mutex> lock(mutex_);
  return grids_.emplace(std::make_pair(&terrain, key), grid).first->second;
}

DrivingObserver::DrivingObserver(const DrivingObservationConfig& config, bool teacher, bool student,
                                 std::shared_ptr<PlanningGridCache> grids)
    : config_(config), teacher_(teacher), student_(student), grids_(std::move(grids)) {
  validate(config);
  const bool dense_for_student = student_ && config_.student_guidance == StudentGuidance::dense;
  if ((teacher_ || dense_for_student) && config_.dense_source == DenseSource::mppi) {
    dense_planner_ = std::make_unique<MppiPlanner>("mppi-d");
    dense_planner_->mutable_parameters().configure({{"budget", config_.dense_budget}}, "dense guidance");
  }
  if (student_ && config_.sparse_source == SparseSource::mppi) {
    sparse_planner_ = std::make_unique<SparsePlanner>("mppi-s");
    sparse_planner_->mutable_parameters().configure({{"budget", config_.sparse_budget},
                                                     {"waypoint_spacing", config_.sparse_spacing_m}},
                                                    "sparse guidance");
  }
}

ObservationSpec DrivingObserver::spec() const {
  ObservationSpec spec;
  const bool student_depth = student_ && config_.student_sensor == StudentSensor::depth;
  spec.height_patch = teacher_ || (student_ && !student_depth);
  spec.height_patch_size = config_.height_patch_size;
  spec.height_patch_resolution = config_.height_patch_resolution_m;
  spec.depth = student_depth;
  spec.camera_width = spec.camera_height = config_.camera_size;
  return spec;
}

void DrivingObserver::reset(const EpisodeContext& context) {
  if (!context.route || !context.terrain) throw InputError("driving observation: needs the route and the terrain");
  route_ = context.route;
  vehicle_ = context.vehicle;
  reference_ = Polyline(route_->reference_path.size() >= 2 ? route_->reference_path
                                                            : std::vector<Vec2>{route_->start.position(), route_->goal});
  reference_progress_ = 0.0;
  auto grid_for = [&](Planner& planner) {
    return grids_ ? grids_->get(*context.terrain, planner.parameters())
                  : Planner::build_grid(*context.terrain, planner.parameters());
  };
  if (dense_planner_) dense_planner_->reset(grid_for(*dense_planner_), vehicle_, derive_seed(context.seed, {1}));
  if (sparse_planner_) sparse_planner_->reset(grid_for(*sparse_planner_), vehicle_, derive_seed(context.seed, {2}));
  have_dense_ = have_sparse_ = false;
  // a base tracker (teacher_base / student_base pid): default gains, on the reference path until the
  // first plan
  const auto start_tracker = [&](PidTracker& tracker) {
    Parameters defaults;
    PidTracker::declare(defaults);
    tracker.configure(defaults);
    tracker.reset(vehicle_, context.control_dt);
    tracker.set_path(reference_.points());
  };
  if (teacher_ && config_.teacher_base == TeacherBase::pid) {
    start_tracker(tracker_);
    tracker_speed_ = -1.0;
  }
  first_frame_ = true;
  dense_path_.clear();
  dense_polyline_ = Polyline();
  dense_progress_ = 0.0;
  sparse_waypoints_.clear();
  if (student_ && config_.student_base == TeacherBase::pid) start_tracker(student_tracker_);
  if (student_ && config_.sparse_source == SparseSource::reference) {
    // fixed for the episode: every sparse_spacing_m of arc length, ending at the goal
    for (double s = config_.sparse_spacing_m; s < reference_.length(); s += config_.sparse_spacing_m)
      sparse_waypoints_.push_back(reference_.point_at(s));
    sparse_waypoints_.push_back(route_->goal);
    have_sparse_ = true;
    if (config_.student_base == TeacherBase::pid) student_tracker_.set_path(sparse_waypoints_);
  }
  frames_.clear();
}

void DrivingObserver::restart_dense_plan() {
  have_dense_ = false;
  if (dense_planner_) dense_planner_->forget_solution();
}

void DrivingObserver::update_dense(const Observation& observation) {
  const Vec2 p = observation.state.pose.position();
  reference_progress_ = reference_.project(p, reference_progress_ - 5.0, reference_progress_ + 30.0);
  if (config_.dense_source == DenseSource::reference) return;
  const double time = observation.state.time;
  if (have_dense_ && time - dense_time_ < config_.dense_replan_period_s - 1e-9) return;
  PlanRequest request;
  request.state = model_state_from(observation, vehicle_);
  request.guidance = route_->reference_path;
  request.goal = route_->goal;
  request.time = time;
  const Plan plan = dense_planner_->plan(request);
  if (config_.teacher_base == TeacherBase::pid && !plan.waypoints.empty()) {
    // as mppi-d+pid follows its plan (planner_controllers.cc)
    tracker_.set_path(plan.waypoints);
    if (!plan.trajectory.empty()) {
      const size_t ahead = std::min(plan.trajectory.size() - 1,
                                    static_cast<size_t>(std::lround(1.0 / dense_planner_->model().config().dt)));
      tracker_speed_ = plan.trajectory[ahead].speed;
    }
  }
  dense_path_ = continue_along(plan.waypoints, reference_, config_.dense_spacing_m);
  dense_polyline_ = Polyline(dense_path_);
  dense_progress_ = 0.0;
  dense_time_ = time;
  have_dense_ = true;
}

void DrivingObserver::update_sparse(const Observation& observation) {
  if (config_.sparse_source == SparseSource::reference) return;
  const double time = observation.state.time;
  bool due = !have_sparse_ || time - sparse_time_ >= config_.sparse_replan_period_s - 1e-9;
  const Vec2 p = observation.state.pose.position();
  if (!due && sparse_waypoints_.size() >= 2 && time - sparse_time_ >= config_.sparse_min_replan_interval_s - 1e-9) {
    const Polyline path(sparse_waypoints_);
    due = (path.point_at(path.project(p)) - p).norm() > config_.sparse_deviation_m;
  }
  if (!due) return;
  PlanRequest request;
  request.state = model_state_from(observation, vehicle_);
  request.guidance = route_->reference_path;
  request.goal = route_->goal;
  request.time = time;
  sparse_waypoints_ = sparse_planner_->plan(request).waypoints;
  sparse_time_ = time;
  have_sparse_ = true;
  // as mppi-s+pid follows its waypoints (planner_controllers.cc)
  if (config_.student_base == TeacherBase::pid && !sparse_waypoints_.empty()) student_tracker_.set_path(sparse_waypoints_);
}

std::vector<float> proprioception_features(const Observation& obs) {
  const VehicleState& s = obs.state;
  return {clampf(s.speed / 10.0, 5.0), clampf(s.lateral_speed / 5.0, 5.0), clampf(s.vertical_speed / 5.0, 5.0),
          clampf(s.yaw_rate, 5.0),     clampf(s.roll, 3.2),                 clampf(s.pitch, 3.2),
          float(obs.previous_action.steer), float(obs.previous_action.throttle)};
}

std::vector<float> teacher_features(const DrivingObservationConfig& config, const Observation& obs,
                                    const std::vector<Vec2>& dense_points, Vec2 goal_world, const Action* base) {
  std::vector<float> v = proprioception_features(obs);
  v.reserve(teacher_observation_size(config));
  OFFROAD_CHECK(static_cast<int>(dense_points.size()) == config.dense_points, "dense point count");
  // body frame, scaled by the span they cover (Polyline::resample clamps at the end of the path)
  const double scale = 1.0 / (config.dense_points * config.dense_spacing_m);
  for (const Vec2& w : dense_points) {
    const Vec2 local = obs.state.pose.to_local(w);
    v.push_back(clampf(local.x * scale, 3.0));
    v.push_back(clampf(local.y * scale, 3.0));
  }
  const Vec2 goal = obs.state.pose.to_local(goal_world);
  const double distance = std::hypot(goal.x, goal.y);
  v.push_back(float(distance > 1e-6 ? goal.x / distance : 1.0));
  v.push_back(float(distance > 1e-6 ? goal.y / distance : 0.0));
  v.push_back(clampf(distance / 100.0, 10.0));
  if (static_cast<int>(obs.height_patch.heights.size()) != config.height_patch_size * config.height_patch_size)
    throw std::logic_error("internal error: the observation has no height patch of the configured size");
  for (float h : obs.height_patch.heights) v.push_back(clampf(h / 2.0, 5.0));
  if (config.teacher_base == TeacherBase::pid) {
    if (!base) throw std::logic_error("internal error: a teacher with a tracker base needs the base action");
    v.push_back(clampf(base->steer, 1.0));
    v.push_back(clampf(base->throttle, 1.0));
  }
  OFFROAD_CHECK(static_cast<int>(v.size()) == teacher_observation_size(config), "teacher observation size");
  return v;
}

std::vector<Vec2> DrivingObserver::dense_points_now(const Observation& obs) {
  // once per assemble(): the teacher and a dense-guided student read the same points
  if (dense_now_valid_) return dense_now_;
  update_dense(obs);
  const Vec2 p = obs.state.pose.position();
  if (config_.dense_source == DenseSource::reference) {
    dense_now_ = reference_.resample(reference_progress_, config_.dense_spacing_m, config_.dense_points);
  } else {
    dense_progress_ = dense_polyline_.project(p, dense_progress_ - 2.0, dense_progress_ + 20.0);
    dense_now_ = dense_polyline_.resample(dense_progress_, config_.dense_spacing_m, config_.dense_points);
  }
  dense_now_valid_ = true;
  return dense_now_;
}

std::vector<float> DrivingObserver::teacher_vector(const Observation& obs) {
  const std::vector<Vec2> points = dense_points_now(obs);
  if (config_.teacher_base == TeacherBase::pid) {
    const Action base = tracker_.track(obs.state, tracker_speed_);
    return teacher_features(config_, obs, points, route_->goal, &base);
  }
  return teacher_features(config_, obs, points, route_->goal);
}

std::vector<float> DrivingObserver::student_vector(const Observation& obs) {
  std::vector<float> v = proprioception_features(obs);
  if (config_.student_guidance == StudentGuidance::dense) {
    // the teacher's dense points, scaled as in the teacher vector
    const double scale = 1.0 / (config_.dense_points * config_.dense_spacing_m);
    for (const Vec2& w : dense_points_now(obs)) {
      const Vec2 local = obs.state.pose.to_local(w);
      v.push_back(clampf(local.x * scale, 3.0));
      v.push_back(clampf(local.y * scale, 3.0));
    }
    append_student_extras(obs, v);
    return v;
  }
  update_sparse(obs);
  // the next waypoints are those more than a metre ahead of the vehicle's projection on them
  const Vec2 p = obs.state.pose.position();
  size_t next = sparse_waypoints_.size() - 1;
  if (sparse_waypoints_.size() >= 2) {
    const Polyline path(sparse_waypoints_);
    const double s = path.project(p);
    double arc = 0.0;
    for (size_t k = 0; k < sparse_waypoints_.size(); ++k) {
      if (k > 0) arc += (sparse_waypoints_[k] - sparse_waypoints_[k - 1]).norm();
      if (arc > s + 1.0) {
        next = k;
        break;
      }
    }
  }
  for (int j = 0; j < config_.sparse_points; ++j) {
    const Vec2 local = obs.state.pose.to_local(sparse_waypoints_[std::min(next + j, sparse_waypoints_.size() - 1)]);
    v.push_back(clampf(local.x / config_.sparse_spacing_m, 5.0));
    v.push_back(clampf(local.y / config_.sparse_spacing_m, 5.0));
  }
  append_student_extras(obs, v);
  return v;
}

void DrivingObserver::append_student_extras(const Observation& obs, std::vector<float>& v) {
  if (config_.student_sensor == StudentSensor::height_patch) {
    if (static_cast<int>(obs.height_patch.heights.size()) != config_.height_patch_size * config_.height_patch_size)
      throw std::logic_error("internal error: the observation has no height patch of the configured size");
    for (float h : obs.height_patch.heights) v.push_back(clampf(h / 2.0, 5.0));  // as the teacher's
  }
  if (config_.student_base == TeacherBase::pid) {
    const Action base = student_tracker_.track(obs.state);
    v.push_back(clampf(base.steer, 1.0));
    v.push_back(clampf(base.throttle, 1.0));
  }
  OFFROAD_CHECK(static_cast<int>(v.size()) == student_vector_size(config_), "student observation size");
}

void DrivingObserver::push_depth(const Image& depth) {
  const size_t frame = static_cast<size_t>(config_.camera_size) * config_.camera_size;
  if (depth.data.size() != frame || depth.channels != 1)
    throw std::logic_error("internal error: the observation has no depth image of the configured size");
  std::vector<float> scaled(frame);
  const double inverse = 1.0 / config_.max_depth_m;
  for (size_t i = 0; i < frame; ++i) scaled[i] = static_cast<float>(std::clamp(depth.data[i] * inverse, 0.0, 1.0));
  if (first_frame_ || frames_.size() != frame * config_.frame_stack) {
    frames_.clear();
    for (int k = 0; k < config_.frame_stack; ++k) frames_.insert(frames_.end(), scaled.begin(), scaled.end());
  } else {
    std::move(frames_.begin() + frame, frames_.end(), frames_.begin());
    std::copy(scaled.begin(), scaled.end(), frames_.end() - frame);
  }
}

DrivingObserver::Assembled DrivingObserver::assemble(const Observation& observation) {
  OFFROAD_CHECK(route_, "DrivingObserver::assemble before reset");
  dense_now_valid_ = false;
  Assembled out;
  if (teacher_) out.teacher = teacher_vector(observation);
  if (student_) {
    out.student = student_vector(observation);
    if (config_.student_sensor == StudentSensor::depth) {
      push_depth(observation.depth);
      out.image = frames_;
    }
  }
  first_frame_ = false;
  return out;
}

}  // namespace offroad::learning
