// A Python policy as an offroad::Controller, so the harness runs it like any C++ controller: the
// same episodes, records, metrics and tables (docs/python.md, "Python controllers").
//
// The controller observes what the env of its observation kind observes (env_spec.h) and assembles
// the same vectors with the same code (learning::DrivingObserver), so a policy trained on
// `offroad.make(..., observation=K)` is evaluated on exactly those observations. Per decision it
// takes the GIL, calls the policy with the observation (a numpy vector; for the student a dict of
// "vector" and "image") and reads back (steer, throttle). A Python exception becomes a C++ one
// whose message is the Python traceback, so it ends only its episode, as controller_error.
//
// The policy object: a class is instantiated once per controller (one per harness thread);
// anything else is shared. It is called as policy.act(obs) if it has `act`, else policy(obs), and
// policy.reset(info) is called at each episode's start if it has `reset`, with info a dict of the
// route id and the episode's controller seed.
#pragma once

#include <memory>
#include <string>

#include <pybind11/pybind11.h>

#include "learning/driving_observation.h"
#include "offroad/registry.h"
#include "python/env_spec.h"

namespace offroad::python {

class PythonController : public Controller {
 public:
  /// `policy` as above. Call with the GIL held.
  PythonController(std::string name, const pybind11::object& policy, ObservationKind kind);
  ~PythonController() override;
  std::string name() const override { return name_; }
  ObservationSpec observation_spec() const override { return observer_.spec(); }
  void reset(const EpisodeContext& context) override;

 protected:
  Action decide(const Observation& observation) override;

 private:
  std::string name_;
  ObservationKind kind_;
  int vector_size_;
  learning::DrivingObserver observer_;
  std::unique_ptr<pybind11::object> policy_;  ///< released with the GIL held
};

/// The traceback of the Python error being handled, formatted by Python's traceback module. Call
/// with the GIL held, inside the catch of `error`.
std::string python_traceback(pybind11::error_already_set& error);

/// A registry entry "name" running `policy` (a factory that makes a PythonController per call; the
/// factory holds the policy and takes the GIL to make or drop its reference). Call with the GIL held.
ControllerFactory python_controller_factory(const std::string& name, const std::string& description,
                                            const pybind11::object& policy, ObservationKind kind);

}  // namespace offroad::python
