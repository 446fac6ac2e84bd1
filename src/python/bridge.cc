// liboffroad_python.so: Python controllers for the `offroad` binary (`offroad eval --controller
// py:module:Callable`, `--plugin py:module:Callable`). The CLI loads this library only when a
// command names such a controller (src/cli/python_controllers.cc), so the binary itself never
// links Python. The first registration starts an embedded interpreter and releases its GIL, which
// the harness's episode threads then take per decision (python_controller.h).
#include <string>

#include <pybind11/embed.h>

#include "offroad/error.h"
#include "python/python_controller.h"

namespace py = pybind11;

namespace {

void start_interpreter() {
  if (Py_IsInitialized()) return;
  // no signal handlers: Ctrl-C stays the harness's (a run stops and can be resumed)
  py::initialize_interpreter(false);
  {
    // `py:module:...` names a module on PYTHONPATH or in the working directory
    py::module_ sys = py::module_::import("sys");
    py::list path = sys.attr("path");
    const py::object cwd = py::module_::import("os").attr("getcwd")();
    if (!path.contains(cwd)) path.insert(0, cwd);
  }
  // the interpreter lives as long as the process (never finalized: controllers may still hold
  // Python objects at exit); the episode threads take the GIL as they need it
  PyEval_SaveThread();
}

}  // namespace

/// Adds the controller `name`, "py:<module>:<attribute>", to `registry`: the module's attribute is
/// the policy (python_controller.h); its `observation` attribute ("student", "teacher" or "state",
/// default "state") says what it observes. Throws InputError naming `name` when the module cannot be
/// imported or lacks the attribute (with Python's message).
extern "C" __attribute__((visibility("default"))) void offroad_python_register(offroad::ControllerRegistry& registry, const std::string& name) {
  using offroad::InputError;
  const size_t colon = name.find(':', 3);
  if (name.rfind("py:", 0) != 0 || colon == std::string::npos || colon == 3 || colon + 1 == name.size())
    throw InputError("controller \"" + name + "\": a Python controller is named py:<module>:<callable>");
  const std::string module_name = name.substr(3, colon - 3), attribute = name.substr(colon + 1);
  start_interpreter();
  py::gil_scoped_acquire gil;
  py::object policy;
  try {
    policy = py::module_::import(module_name.c_str());
    for (size_t start = 0; start <= attribute.size();) {
      const size_t dot = std::min(attribute.find('.', start), attribute.size());
      policy = policy.attr(attribute.substr(start, dot - start).c_str());
      start = dot + 1;
    }
  } catch (py::error_already_set& e) {
    throw InputError("controller \"" + name + "\": " + offroad::python::python_traceback(e));
  }
  const std::string observation =
      py::hasattr(policy, "observation") ? py::str(policy.attr("observation")).cast<std::string>() : "state";
  const offroad::ObservationKind kind = offroad::parse_observation_kind(observation);
  registry.add(offroad::python::python_controller_factory(
      name, "Python policy " + module_name + "." + attribute + " (" + observation + " observation)", policy, kind));
}
