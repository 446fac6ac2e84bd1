#include "learning/driving_env.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/random.h"
#include "offroad/error.h"
#include "render/renderer.h"
#include "terrain/generator.h"

namespace offroad::learning {

namespace {

constexpr int kProprioception = 8;

float clampf(double x, double limit) { return static_cast<float>(std::clamp(x, -limit, limit)); }

}  // namespace

std::vector<DrivingRoute> routes_from_suite(const Suite& suite) {
  std::map<std::string, std::shared_ptr<const Terrain>> cache;
  std::vector<DrivingRoute> out;
  for (const Route& route : suite.routes) {
    const std::string key = route.terrain.preset + "/" + std::to_string(route.terrain.seed) + "/" + route.terrain.params.dump();
    auto& terrain = cache[key];
    if (!terrain) terrain = std::make_shared<const Terrain>(generate_terrain(route.terrain));
    out.push_back({route, terrain});
  }
  if (out.empty()) throw InputError("driving env: suite '" + suite.name + "' has no routes");
  return out;
}

std::vector<DrivingRoute> random_routes(const std::string& preset, int count, int terrain_count,
                                        const RouteOptions& options, uint64_t seed) {
  if (count < 1 || terrain_count < 1) throw InputError("driving env: route and terrain counts must be positive");
  std::vector<DrivingRoute> out;
  for (int k = 0; k < terrain_count && static_cast<int>(out.size()) < count; ++k) {
    TerrainSpec spec{preset, derive_seed(seed, {hash_name("terrain"), uint64_t(k)}), nlohmann::json::object()};
    auto terrain = std::make_shared<const Terrain>(generate_terrain(spec));
    RoutePlanner planner(*terrain, options);
    Rng rng(derive_seed(seed, {hash_name("routes"), uint64_t(k)}));
    const int share = (count - static_cast<int>(out.size()) + (terrain_count - k) - 1) / (terrain_count - k);
    for (int r = 0; r < share; ++r) {
      std::optional<Route> route = random_route(planner, rng);
      if (!route) throw InputError("driving env: no random route found on preset '" + preset + "' (seed " +
                                   std::to_string(spec.seed) + ")");
      route->terrain = spec;
      route->id = preset + "-" + std::to_string(k) + "-" + std::to_string(r);
      route->category = "train";
      out.push_back({std::move(*route), terrain});
    }
  }
  return out;
}

int teacher_observation_size(const DrivingEnvConfig& c) {
  return kProprioception + 2 * c.dense_points + 3 + c.height_patch_size * c.height_patch_size;
}
int student_vector_size(const DrivingEnvConfig& c) { return kProprioception + 2 * c.sparse_points; }

ObservationLayout driving_layout(const DrivingEnvConfig& c) {
  ObservationLayout layout;
  if (c.observation == DrivingObservationKind::teacher) {
    layout.vector_size = teacher_observation_size(c);
  } else {
    layout.vector_size = student_vector_size(c);
    layout.image_channels = c.frame_stack;
    layout.image_height = layout.image_width = c.camera_size;
  }
  if (c.privileged_teacher) layout.privileged_size = teacher_observation_size(c);
  return layout;
}

DrivingEnv::DrivingEnv(std::shared_ptr<const std::vector<DrivingRoute>> routes, const DrivingEnvConfig& config)
    : routes_(std::move(routes)), config_(config), layout_(driving_layout(config)) {
  if (!routes_ || routes_->empty()) throw InputError("driving env: no routes");
  if (config.dense_points < 1 || config.sparse_points < 1 || config.height_patch_size < 1 || config.camera_size < 8 ||
      config.frame_stack < 1 || !(config.sparse_spacing_m > 0) || !(config.dense_spacing_m > 0) ||
      !(config.max_depth_m > 0))
    throw InputError("driving env: observation sizes and spacings must be positive (camera_size >= 8)");
  const bool teacher = config.observation == DrivingObservationKind::teacher || config.privileged_teacher;
  spec_.route = teacher;
  spec_.route_points = config.dense_points;
  spec_.route_spacing = config.dense_spacing_m;
  spec_.height_patch = teacher;
  spec_.height_patch_size = config.height_patch_size;
  spec_.height_patch_resolution = config.height_patch_resolution_m;
}

DrivingEnv::~DrivingEnv() = default;

EnvObservation DrivingEnv::reset(uint64_t seed) {
  Rng rng(seed);
  const int index = static_cast<int>(rng.below(routes_->size()));
  if (index != route_index_ || !world_) {
    const DrivingRoute& r = (*routes_)[index];
    world_.reset();
    world_ = std::make_unique<World>(r.route, r.terrain, config_.world);
    route_index_ = index;
    // sparse waypoints every sparse_spacing_m of arc length, ending at the goal
    sparse_arc_.clear();
    sparse_points_.clear();
    const std::vector<Vec2>& path = r.route.reference_path;
    double arc = 0.0, next = config_.sparse_spacing_m;
    for (size_t i = 1; i < path.size(); ++i) {
      const Vec2 a = path[i - 1], b = path[i];
      const double len = std::hypot(b.x - a.x, b.y - a.y);
      while (len > 0 && next <= arc + len) {
        const double u = (next - arc) / len;
        sparse_arc_.push_back(next);
        sparse_points_.push_back({a.x + u * (b.x - a.x), a.y + u * (b.y - a.y)});
        next += config_.sparse_spacing_m;
      }
      arc += len;
    }
    sparse_arc_.push_back(arc);
    sparse_points_.push_back(r.route.goal);
  }
  world_->reset(seed);
  last_progress_ = world_->progress();
  return observe(true);
}

std::vector<float> DrivingEnv::proprioception(const Observation& obs) const {
  const VehicleState& s = obs.state;
  return {clampf(s.speed / 10.0, 5.0), clampf(s.lateral_speed / 5.0, 5.0), clampf(s.vertical_speed / 5.0, 5.0),
          clampf(s.yaw_rate, 5.0),     clampf(s.roll, 3.2),                 clampf(s.pitch, 3.2),
          float(obs.previous_action.steer), float(obs.previous_action.throttle)};
}

std::vector<float> DrivingEnv::teacher_vector(const Observation& obs) const {
  std::vector<float> v = proprioception(obs);
  v.reserve(teacher_observation_size(config_));
  // Dense waypoints, body frame, scaled by the span they cover; padded with the last one at the end
  // of the route.
  const double scale = 1.0 / (config_.dense_points * config_.dense_spacing_m);
  for (int k = 0; k < config_.dense_points; ++k) {
    Vec2 p = obs.route_ahead.empty() ? Vec2{} : obs.route_ahead[std::min<size_t>(k, obs.route_ahead.size() - 1)];
    v.push_back(clampf(p.x * scale, 3.0));
    v.push_back(clampf(p.y * scale, 3.0));
  }
  const Vec2 goal = obs.state.pose.to_local(world_->route().goal);
  const double distance = std::hypot(goal.x, goal.y);
  v.push_back(float(distance > 1e-6 ? goal.x / distance : 1.0));
  v.push_back(float(distance > 1e-6 ? goal.y / distance : 0.0));
  v.push_back(clampf(distance / 100.0, 10.0));
  for (float h : obs.height_patch.heights) v.push_back(clampf(h / 2.0, 5.0));
  OFFROAD_CHECK(static_cast<int>(v.size()) == teacher_observation_size(config_), "teacher observation size");
  return v;
}

std::vector<float> DrivingEnv::student_vector(const Observation& obs) const {
  std::vector<float> v = proprioception(obs);
  const double progress = world_->progress();
  size_t k = 0;
  while (k + 1 < sparse_arc_.size() && sparse_arc_[k] <= progress + 1.0) ++k;
  for (int j = 0; j < config_.sparse_points; ++j) {
    const Vec2 p = obs.state.pose.to_local(sparse_points_[std::min(k + j, sparse_points_.size() - 1)]);
    v.push_back(clampf(p.x / config_.sparse_spacing_m, 5.0));
    v.push_back(clampf(p.y / config_.sparse_spacing_m, 5.0));
  }
  return v;
}

std::vector<float> DrivingEnv::depth_stack(bool first) {
  const std::thread::id me = std::this_thread::get_id();
  std::unique_ptr<Renderer>& renderer = renderers_[me];
  if (!renderer || renderer_models_[me] != world_->model()) {
    renderer = std::make_unique<Renderer>(world_->model(), config_.camera_size, config_.camera_size);
    renderer_models_[me] = world_->model();
  }
  const Image depth = renderer->depth(world_->data(), config_.camera_size, config_.camera_size);
  const size_t frame = static_cast<size_t>(config_.camera_size) * config_.camera_size;
  OFFROAD_CHECK(depth.data.size() == frame, "depth image size");
  std::vector<float> scaled(frame);
  for (size_t i = 0; i < frame; ++i)
    scaled[i] = static_cast<float>(std::clamp(depth.data[i] / config_.max_depth_m, 0.0, 1.0));
  if (first || frames_.size() != frame * config_.frame_stack) {
    frames_.clear();
    for (int k = 0; k < config_.frame_stack; ++k) frames_.insert(frames_.end(), scaled.begin(), scaled.end());
  } else {
    std::move(frames_.begin() + frame, frames_.end(), frames_.begin());
    std::copy(scaled.begin(), scaled.end(), frames_.end() - frame);
  }
  return frames_;
}

EnvObservation DrivingEnv::observe(bool first) {
  const Observation obs = world_->observe(spec_);
  EnvObservation out;
  if (config_.observation == DrivingObservationKind::teacher) {
    out.vector = teacher_vector(obs);
  } else {
    out.vector = student_vector(obs);
    out.image = depth_stack(first);
  }
  if (config_.privileged_teacher) out.privileged = teacher_vector(obs);
  return out;
}

EnvStep DrivingEnv::step(const std::vector<float>& action) {
  OFFROAD_CHECK(world_, "DrivingEnv::step before reset");
  OFFROAD_CHECK(action.size() == 2, "driving actions are (steer, throttle)");
  const DrivingRewardConfig& w = config_.reward;
  const Action previous = world_->previous_action();
  const Action a{std::clamp(double(action[0]), -1.0, 1.0), std::clamp(double(action[1]), -1.0, 1.0)};
  const StepResult result = world_->step(a);

  EnvStep out;
  const double progress = world_->progress();
  const double speed = world_->state().speed;
  const double ds = a.steer - previous.steer, dt = a.throttle - previous.throttle;
  out.reward = w.progress_coef * (progress - last_progress_) +
               w.speed_coef * std::clamp(speed, 0.0, w.target_speed) / w.target_speed -
               w.collision_coef * result.new_collisions - w.smoothness_coef * (ds * ds + dt * dt);
  last_progress_ = progress;
  switch (result.outcome) {
    case Outcome::none:
      break;
    case Outcome::success:
      out.reward += w.success_bonus;
      out.terminated = out.success = true;
      break;
    case Outcome::timeout:
    case Outcome::stuck:
      out.reward -= w.timeout_penalty;
      out.truncated = true;
      break;
    default:
      out.reward -= w.failure_penalty;
      out.terminated = true;
      break;
  }
  out.observation = observe(false);
  return out;
}

std::unique_ptr<ThreadedVecEnv> make_driving_envs(std::shared_ptr<const std::vector<DrivingRoute>> routes,
                                                  const DrivingEnvConfig& config, int num_envs, ThreadPool* pool) {
  std::vector<std::unique_ptr<Env>> envs;
  for (int i = 0; i < num_envs; ++i) envs.push_back(std::make_unique<DrivingEnv>(routes, config));
  return std::make_unique<ThreadedVecEnv>(std::move(envs), pool);
}

}  // namespace offroad::learning
