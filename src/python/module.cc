// The compiled part of the Python package, `offroad._offroad` (python/offroad/ wraps it in the
// Gymnasium API; docs/python.md). Everything here converts and forwards: the envs are gym_env.h's
// and gym_vec_env.h's (the C++ training env), the evaluation is the harness's, so Python runs the
// same code as the C++ learners and the CLI. The GIL is released around every env step, reset and
// evaluation; observations are numpy arrays over the buffers the C++ side filled (no copy).
#include <chrono>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <nlohmann/json.hpp>

#include "core/random.h"
#include "harness/evaluation.h"
#include "harness/metrics.h"
#include "offroad/error.h"
#include "offroad/version.h"
#include "python/gym_vec_env.h"
#include "python/numpy_array.h"
#include "python/python_controller.h"

namespace py = pybind11;
using namespace offroad;
using namespace offroad::python;

namespace {

/// The observation as the Python env returns it: the vector, and the image (C x H x W) or None.
py::tuple observation_tuple(rl::EnvObservation&& o, const rl::ObservationLayout& layout) {
  py::object image = py::none();
  if (layout.has_image())
    image = take_array(std::move(o.image), {layout.image_channels, layout.image_height, layout.image_width});
  return py::make_tuple(take_array(std::move(o.vector), {layout.vector_size}), image);
}

py::dict info_dict(EnvInfo&& info) {
  py::dict d;
  d["route"] = info.route;
  d["outcome"] = info.outcome;
  d["completion"] = info.completion;
  d["progress_m"] = info.progress_m;
  d["time_s"] = info.time_s;
  d["collisions"] = info.collisions;
  std::vector<float> xy;
  for (const Vec2& p : info.waypoints) {
    xy.push_back(float(p.x));
    xy.push_back(float(p.y));
  }
  d["waypoints"] = take_array(std::move(xy), {py::ssize_t(info.waypoints.size()), 2});
  return d;
}

py::dict layout_dict(const rl::ObservationLayout& layout) {
  py::dict d;
  d["vector_size"] = layout.vector_size;
  d["image_shape"] = layout.has_image() ? py::object(py::make_tuple(layout.image_channels, layout.image_height,
                                                                    layout.image_width))
                                        : py::object(py::none());
  return d;
}

py::object vec_result(VecResult&& r, const rl::ObservationLayout& layout, int n) {
  py::object images = py::none();
  if (layout.has_image())
    images = take_array(std::move(r.images), {n, layout.image_channels, layout.image_height, layout.image_width});
  py::list finals;
  for (size_t k = 0; k < r.ended.size(); ++k)
    finals.append(py::make_tuple(r.ended[k], observation_tuple(std::move(r.final_observations[k]), layout),
                                 info_dict(std::move(r.final_infos[k]))));
  return py::make_tuple(take_array(std::move(r.vectors), {n, layout.vector_size}), images,
                        take_array(std::move(r.rewards), {n}), take_array(std::move(r.terminated), {n}),
                        take_array(std::move(r.truncated), {n}), finals);
}

/// The plain C++ training env (learning::DrivingEnv) on the same routes and config, driven by
/// `actions` from reset(seed) until the episode ends or the actions run out: the reference the
/// tests compare the Python env with, step by step.
py::list reference_rollout(const std::string& suite, const std::string& route, const std::string& observation,
                           uint64_t seed, const std::vector<std::array<float, 2>>& actions) {
  const ObservationKind kind = parse_observation_kind(observation);
  const learning::DrivingEnvConfig config = driving_env_config(kind);
  const int size = observation_vector_size(kind, config);
  std::vector<std::tuple<std::vector<float>, std::vector<float>, double, bool, bool>> steps;
  {
    py::gil_scoped_release release;
    learning::DrivingEnv env(env_routes(suite, route), config);
    rl::EnvObservation o = env.reset(seed);
    steps.emplace_back(std::vector<float>(o.vector.begin(), o.vector.begin() + size), o.image, 0.0, false, false);
    for (const auto& a : actions) {
      rl::EnvStep s = env.step({a[0], a[1]});
      steps.emplace_back(std::vector<float>(s.observation.vector.begin(), s.observation.vector.begin() + size),
                         s.observation.image, s.reward, s.terminated, s.truncated);
      if (s.terminated || s.truncated) break;
    }
  }
  py::list out;
  for (auto& [vector, image, reward, terminated, truncated] : steps)
    out.append(py::make_tuple(take_array(std::move(vector), {size}), take_array(std::move(image), {py::ssize_t(image.size())}),
                              reward, terminated, truncated));
  return out;
}

/// Seconds `steps` steps of the plain C++ training env take (from reset(seed), reset again when an
/// episode ends, resets not timed), each with (steer, throttle): what bench/python_env_bench.py
/// compares the Python env's step with, in the same process.
double time_training_env(const std::string& suite, const std::string& route, const std::string& observation,
                         uint64_t seed, int steps, float steer, float throttle) {
  const ObservationKind kind = parse_observation_kind(observation);
  const learning::DrivingEnvConfig config = driving_env_config(kind);
  py::gil_scoped_release release;
  learning::DrivingEnv env(env_routes(suite, route), config);
  env.reset(seed);
  double seconds = 0.0;
  for (int k = 0; k < steps; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    const rl::EnvStep s = env.step({steer, throttle});
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (s.terminated || s.truncated) env.reset(derive_seed(seed, {uint64_t(k)}));
  }
  return seconds;
}

/// Runs `policy` under the harness (run_evaluation) as `config.controller`, on a copy of the default
/// registry with the policy added under that name; returns the run's summary, metrics and records
/// as JSON text.
std::string evaluate(const py::object& policy, const std::string& observation, const EvalConfig& config) {
  const ObservationKind kind = parse_observation_kind(observation);
  auto registry = std::make_unique<ControllerRegistry>(default_registry());
  registry->add(python_controller_factory(config.controller, "Python policy (" +
                                              std::string(observation_kind_name(kind)) + " observation)", policy, kind));
  nlohmann::json result;
  {
    py::gil_scoped_release release;
    EvalResult r = run_evaluation(config, *registry);
    result["summary"] = r.summary;
    result["metrics"] = to_json(r.metrics);
    result["records"] = nlohmann::json::array();
    for (const EpisodeRecord& record : r.records) result["records"].push_back(to_json(record));
  }
  return result.dump();
}

}  // namespace

PYBIND11_MODULE(_offroad, m) {
  m.doc() = "offroad-bench's C++ core (the offroad package wraps it; docs/python.md)";
  m.attr("__version__") = kVersion;
  static py::exception<InputError> input_error(m, "InputError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      input_error(e.what());
    }
  });

  py::class_<GymEnv>(m, "Env")
      .def(py::init([](const std::string& suite, const std::string& route, const std::string& observation) {
             const ObservationKind kind = parse_observation_kind(observation);
             py::gil_scoped_release release;
             return std::make_unique<GymEnv>(suite, route, kind);
           }),
           py::arg("suite"), py::arg("route"), py::arg("observation"))
      .def_property_readonly("layout", [](const GymEnv& e) { return layout_dict(e.layout()); })
      .def("reset",
           [](GymEnv& e, uint64_t seed) {
             rl::EnvObservation o;
             {
               py::gil_scoped_release release;
               o = e.reset(seed);
             }
             return observation_tuple(std::move(o), e.layout());
           })
      .def("step",
           [](GymEnv& e, float steer, float throttle) {
             rl::EnvStep s;
             {
               py::gil_scoped_release release;
               s = e.step(steer, throttle);
             }
             return py::make_tuple(observation_tuple(std::move(s.observation), e.layout()), s.reward, s.terminated,
                                   s.truncated);
           })
      .def("info", [](const GymEnv& e) { return info_dict(e.info()); })
      .def("render", [](GymEnv& e, int width, int height, const std::string& camera) {
        cv::Mat rgb;
        {
          py::gil_scoped_release release;
          rgb = e.render(width, height, camera);
        }
        std::vector<uint8_t> pixels(rgb.data, rgb.data + rgb.total() * rgb.elemSize());
        return take_array(std::move(pixels), {rgb.rows, rgb.cols, 3});
      });

  py::class_<GymVecEnv>(m, "VecEnv")
      .def(py::init([](const std::string& suite, const std::string& route, const std::string& observation, int n,
                       int threads) {
             const ObservationKind kind = parse_observation_kind(observation);
             py::gil_scoped_release release;
             return std::make_unique<GymVecEnv>(suite, route, kind, n, threads);
           }),
           py::arg("suite"), py::arg("route"), py::arg("observation"), py::arg("n"), py::arg("threads"))
      .def_property_readonly("num_envs", &GymVecEnv::num_envs)
      .def_property_readonly("layout", [](const GymVecEnv& e) { return layout_dict(e.layout()); })
      .def("reset",
           [](GymVecEnv& e, uint64_t seed) {
             VecResult r;
             {
               py::gil_scoped_release release;
               r = e.reset(seed);
             }
             return vec_result(std::move(r), e.layout(), e.num_envs());
           })
      .def("step",
           [](GymVecEnv& e, py::array_t<float, py::array::c_style | py::array::forcecast> actions) {
             if (actions.ndim() != 2 || actions.shape(0) != e.num_envs() || actions.shape(1) != 2)
               throw InputError("step(): actions must have shape (" + std::to_string(e.num_envs()) + ", 2)");
             VecResult r;
             {
               py::gil_scoped_release release;
               r = e.step(actions.data());
             }
             return vec_result(std::move(r), e.layout(), e.num_envs());
           })
      .def("info", [](const GymVecEnv& e, int env) { return info_dict(e.info(env)); });

  m.def("reference_rollout", &reference_rollout, py::arg("suite"), py::arg("route"), py::arg("observation"),
        py::arg("seed"), py::arg("actions"));
  m.def("time_training_env", &time_training_env, py::arg("suite"), py::arg("route"), py::arg("observation"),
        py::arg("seed"), py::arg("steps"), py::arg("steer"), py::arg("throttle"));
  py::class_<EvalConfig>(m, "EvalConfig", "harness/evaluation.h's EvalConfig: what offroad.evaluate sets")
      .def(py::init<>())
      .def_readwrite("controller", &EvalConfig::controller)
      .def_readwrite("suite", &EvalConfig::suite)
      .def_readwrite("routes", &EvalConfig::routes)
      .def_readwrite("repeats", &EvalConfig::repeats)
      .def_readwrite("seed", &EvalConfig::seed)
      .def_readwrite("jobs", &EvalConfig::jobs)
      .def_readwrite("resume", &EvalConfig::resume)
      .def_readwrite("overwrite", &EvalConfig::overwrite)
      .def_readwrite("progress", &EvalConfig::progress)
      .def_property(
          "out", [](const EvalConfig& c) { return c.out_dir.string(); },
          [](EvalConfig& c, const std::string& out) { c.out_dir = out; })
      .def_property(
          "decision_limit", [](const EvalConfig& c) { return c.episode.decision_time_limit_s; },
          [](EvalConfig& c, double limit) { c.episode.decision_time_limit_s = limit; });
  m.def("evaluate", &evaluate, py::arg("policy"), py::arg("observation"), py::arg("config"));
  m.def("derive_seed", [](uint64_t seed, const std::vector<uint64_t>& stream) {
    uint64_t s = seed;
    switch (stream.size()) {
      case 1: s = derive_seed(seed, {stream[0]}); break;
      case 2: s = derive_seed(seed, {stream[0], stream[1]}); break;
      default: throw InputError("derive_seed: one or two stream values");
    }
    return s;
  }, "The C++ seed derivation (core/random.h): env e of make_vec(seed=s) starts with derive_seed(s, [e]).");
  m.def("observation_size", [](const std::string& observation) {
    const ObservationKind kind = parse_observation_kind(observation);
    return observation_vector_size(kind, driving_env_config(kind));
  });
}
