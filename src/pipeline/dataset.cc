#include "pipeline/dataset.h"

#include <cstdio>
#include <memory>
#include <mutex>

#include "core/paths.h"
#include "core/random.h"
#include "core/thread_pool.h"
#include "episode/observation_stage.h"
#include "harness/episode.h"
#include "offroad/error.h"
#include "pipeline/npz_writer.h"
#include "sim/outcomes.h"

namespace offroad {

namespace fs = std::filesystem;

namespace {

/// One episode's transitions: T steps, T + 1 observations (the last one the final state).
struct Episode {
  std::string route, shard, outcome, detail;
  uint64_t seed = 0;
  bool success = false;
  double completion = 0.0, episode_return = 0.0;
  size_t steps = 0;
};

struct Recorder {
  const DatasetConfig& config;
  learning::DrivingEnvConfig env_config;
  int vector_size;
  rl::ObservationLayout layout;

  /// Appends the recorded part of `o` (the kind's vector; the image for the student).
  void keep(const rl::EnvObservation& o, std::vector<float>& vectors, std::vector<float>& images) const {
    vectors.insert(vectors.end(), o.vector.begin(), o.vector.begin() + vector_size);
    if (layout.has_image()) images.insert(images.end(), o.image.begin(), o.image.end());
  }

  Episode run(const learning::DrivingRoute& route, uint64_t seed, Controller& controller, ObservationStage& stage) const {
    auto routes = std::make_shared<const std::vector<learning::DrivingRoute>>(1, route);
    learning::DrivingEnv env(routes, env_config);
    std::vector<float> vectors, images, actions, progress;
    std::vector<double> rewards;
    std::vector<uint8_t> terminals, truncations;
    keep(env.reset(seed), vectors, images);
    const World& world = *env.world();
    EpisodeContext context;
    context.route = &world.route();
    context.terrain = &world.terrain();
    context.vehicle = world.vehicle_info();
    context.control_dt = world.options().control_dt;
    // the controller's streams as an evaluated episode seeds them (harness/episode.cc)
    context.seed = derive_seed(seed, {hash_name(route.route.id.c_str()), hash_name("controller")});
    Episode e;
    e.route = route.route.id;
    e.seed = seed;
    progress.push_back(float(world.progress()));
    ObservationSpec spec;
    std::string fault;
    try {
      controller.reset(context);
      spec = controller.observation_spec();
    } catch (const std::exception& error) {
      fault = std::string("reset: ") + error.what();
    }
    while (fault.empty()) {
      Action action;
      try {
        action = controller.act(stage.observe(world, spec));
      } catch (const std::exception& error) {
        fault = std::string("act: ") + error.what();
        break;
      }
      const rl::EnvStep step = env.step({float(action.steer), float(action.throttle)});
      actions.push_back(float(action.steer));
      actions.push_back(float(action.throttle));
      rewards.push_back(step.reward);
      terminals.push_back(step.terminated);
      truncations.push_back(step.truncated);
      keep(step.observation, vectors, images);
      progress.push_back(float(world.progress()));
      e.episode_return += step.reward;
      if (step.terminated || step.truncated) break;
    }
    const Outcome outcome = fault.empty() ? world.outcome() : Outcome::controller_error;
    e.outcome = outcome_name(outcome);
    e.detail = fault;
    e.success = outcome == Outcome::success;
    e.completion = world.completion();
    e.steps = rewards.size();
    e.shard = "shards/" + e.route + "-seed" + std::to_string(seed) + ".npz";

    const size_t t = e.steps;
    NpzWriter npz;
    npz.add("observations", vectors, {t + 1, size_t(vector_size)});
    if (layout.has_image())
      npz.add("images", images,
              {t + 1, size_t(layout.image_channels), size_t(layout.image_height), size_t(layout.image_width)});
    npz.add("actions", actions, {t, 2});
    npz.add("rewards", rewards, {t});
    npz.add_bool("terminals", terminals, {t});
    npz.add_bool("truncations", truncations, {t});
    npz.add("progress_m", progress, {t + 1});
    npz.add_bool("success", std::vector<uint8_t>{uint8_t(e.success)}, {});
    npz.write(config.out / e.shard);
    return e;
  }
};

nlohmann::json to_json(const Episode& e) {
  return {{"route", e.route},   {"seed", e.seed},         {"shard", e.shard},
          {"steps", e.steps},   {"outcome", e.outcome},   {"success", e.success},
          {"completion", e.completion}, {"return", e.episode_return}, {"detail", e.detail}};
}

}  // namespace

DatasetSummary record_dataset(const DatasetConfig& config, const Suite& suite, const ControllerRegistry& registry) {
  if (config.out.empty()) throw InputError("dataset: --out is required");
  if (config.repeats < 1 || config.jobs < 1) throw InputError("dataset: --repeats and --jobs must be positive");
  const fs::path index_file = config.out / "index.json";
  if (fs::exists(index_file) && !config.overwrite)
    throw InputError(config.out.string() + " already holds a dataset (index.json): pass --overwrite to replace it");
  // a bad name or configuration is refused before any episode runs
  registry.create(config.controller, config.controller_config);
  std::vector<learning::DrivingRoute> all = learning::routes_from_suite(suite);
  if (config.routes > 0 && config.routes < static_cast<int>(all.size())) all.resize(config.routes);

  Recorder recorder{config, driving_env_config(config.observation), 0, {}};
  recorder.vector_size = observation_vector_size(config.observation, recorder.env_config);
  recorder.layout = learning::driving_layout(recorder.env_config);
  if (config.overwrite) fs::remove_all(config.out / "shards");
  fs::create_directories(config.out / "shards");

  const size_t n = all.size() * size_t(config.repeats);
  std::vector<Episode> episodes(n);
  std::vector<std::unique_ptr<Controller>> controllers(config.jobs);
  ObservationStage stage;
  ThreadPool pool(std::min<int>(config.jobs, static_cast<int>(n)));
  std::mutex mutex;
  size_t done = 0;
  pool.parallel_for(n, [&](size_t k, int worker) {
    const learning::DrivingRoute& route = all[k / config.repeats];
    const uint64_t seed = config.seed + k % config.repeats;
    if (!controllers[worker]) controllers[worker] = registry.create(config.controller, config.controller_config);
    episodes[k] = recorder.run(route, seed, *controllers[worker], stage);
    std::lock_guard<std::mutex> lock(mutex);
    ++done;
    if (config.progress)
      std::fprintf(stderr, "[%zu/%zu] %s seed %llu: %s, %zu steps, return %.2f\n", done, n, episodes[k].route.c_str(),
                   static_cast<unsigned long long>(seed), episodes[k].outcome.c_str(), episodes[k].steps,
                   episodes[k].episode_return);
  });

  DatasetSummary summary;
  nlohmann::json index = {{"format", "offroad-dataset"},
                          {"version", 1},
                          {"controller", config.controller},
                          {"controller_config", config.controller_config},
                          {"suite", suite.name},
                          {"observation", observation_kind_name(config.observation)},
                          {"observation_size", recorder.vector_size},
                          {"seed", config.seed},
                          {"repeats", config.repeats},
                          {"reward", learning::to_json(recorder.env_config.reward)},
                          {"observation_config", learning::to_json(recorder.env_config.inputs)}};
  if (recorder.layout.has_image())
    index["image_shape"] = {recorder.layout.image_channels, recorder.layout.image_height, recorder.layout.image_width};
  index["episodes"] = nlohmann::json::array();
  for (const Episode& e : episodes) {
    index["episodes"].push_back(to_json(e));
    ++summary.episodes;
    summary.successes += e.success ? 1 : 0;
    summary.transitions += static_cast<long long>(e.steps);
  }
  index["transitions"] = summary.transitions;
  write_file_atomic(index_file, index.dump(2) + "\n");
  return summary;
}

}  // namespace offroad
