#include "python/python_controller.h"

#include <stdexcept>

#include "python/numpy_array.h"


namespace py = pybind11;

namespace offroad::python {

std::string python_traceback(py::error_already_set& error) {
  try {
    const py::object none = py::none();
    const py::object& trace = error.trace() ? error.trace() : none;
    py::object lines = py::module_::import("traceback").attr("format_exception")(error.type(), error.value(), trace);
    std::string text = py::str("").attr("join")(lines).cast<std::string>();
    while (!text.empty() && text.back() == '\n') text.pop_back();
    return text;
  } catch (const std::exception&) {
    return error.what();
  }
}

PythonController::PythonController(std::string name, const py::object& policy, ObservationKind kind)
    : name_(std::move(name)),
      kind_(kind),
      vector_size_(observation_vector_size(kind, driving_env_config(kind))),
      observer_(driving_env_config(kind).inputs, kind != ObservationKind::student, kind == ObservationKind::student) {
  policy_ = std::make_unique<py::object>(py::isinstance<py::type>(policy) ? policy() : policy);
}

PythonController::~PythonController() {
  py::gil_scoped_acquire gil;
  policy_.reset();
}

void PythonController::reset(const EpisodeContext& context) {
  observer_.reset(context);
  py::gil_scoped_acquire gil;
  try {
    if (py::hasattr(*policy_, "reset")) {
      py::dict info;
      info["route"] = context.route ? context.route->id : std::string();
      info["seed"] = context.seed;
      policy_->attr("reset")(info);
    }
  } catch (py::error_already_set& e) {
    throw std::runtime_error("Python exception in " + name_ + ".reset:\n" + python_traceback(e));
  }
}

Action PythonController::decide(const Observation& observation) {
  learning::DrivingObserver::Assembled assembled = observer_.assemble(observation);
  const rl::ObservationLayout layout = learning::driving_layout(driving_env_config(kind_));
  py::gil_scoped_acquire gil;
  try {
    py::object obs;
    if (kind_ == ObservationKind::student) {
      py::dict d;
      d["vector"] = take_array(std::move(assembled.student), {layout.vector_size});
      d["image"] = take_array(std::move(assembled.image), {layout.image_channels, layout.image_height, layout.image_width});
      obs = d;
    } else {
      assembled.teacher.resize(vector_size_);  // the state: the teacher vector's prefix (env_spec.h)
      obs = take_array(std::move(assembled.teacher), {vector_size_});
    }
    py::object result = py::hasattr(*policy_, "act") ? policy_->attr("act")(obs) : (*policy_)(obs);
    auto action = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(result);
    if (!action || action.size() != 2)
      throw std::runtime_error("Python policy " + name_ + " returned " + py::repr(result).cast<std::string>() +
                               ": expected two numbers (steer, throttle)");
    return {action.at(0), action.at(1)};
  } catch (py::error_already_set& e) {
    throw std::runtime_error("Python exception in " + name_ + ":\n" + python_traceback(e));
  }
}

ControllerFactory python_controller_factory(const std::string& name, const std::string& description,
                                            const py::object& policy, ObservationKind kind) {
  // the factory may be copied and dropped on any thread: the reference is dropped with the GIL held
  auto held = std::shared_ptr<py::object>(new py::object(policy), [](py::object* p) {
    py::gil_scoped_acquire gil;
    delete p;
  });
  ControllerFactory factory;
  factory.name = name;
  factory.description = description;
  factory.origin = "python";
  factory.create = [held, name, kind]() -> std::unique_ptr<Controller> {
    py::gil_scoped_acquire gil;
    try {
      return std::make_unique<PythonController>(name, *held, kind);
    } catch (py::error_already_set& e) {
      throw std::runtime_error("Python exception creating " + name + ":\n" + python_traceback(e));
    }
  };
  return factory;
}

}  // namespace offroad::python
