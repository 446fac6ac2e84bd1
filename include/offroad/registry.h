// The controller registry: a name -> factory table, filled with the built-in controllers in one
// explicit list (src/pipeline/builtin_controllers.cc) and extended by plugins (docs/plugins.md).
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "offroad/controller.h"
#include "offroad/version.h"

namespace offroad {

/// How to make one kind of controller.
struct ControllerFactory {
  std::string name;
  std::string description;
  /// Creates a controller with default parameters.
  std::function<std::unique_ptr<Controller>()> create;
  std::string origin = "built-in";   ///< "built-in" or the plugin file that registered it
};

/// Every controller the harness can run, by unique name: what `offroad list` shows, what `--controller`
/// and the table's rows name.
class ControllerRegistry {
 public:
  /// Adds a factory. Throws InputError if the name is already taken (naming both origins).
  void add(ControllerFactory factory);
  /// Creates the named controller and applies `config` to its parameters. Throws InputError for an
  /// unknown name (listing the known ones) or a bad configuration.
  std::unique_ptr<Controller> create(const std::string& name, const nlohmann::json& config = {}) const;
  bool contains(const std::string& name) const;
  /// The named factory. Throws InputError for an unknown name (listing the known ones).
  const ControllerFactory& factory(const std::string& name) const;
  /// All factories, in registration order.
  const std::vector<ControllerFactory>& factories() const { return factories_; }

 private:
  std::vector<ControllerFactory> factories_;
};

/// The registry with every built-in controller registered.
ControllerRegistry& default_registry();

}  // namespace offroad

/// A plugin exports this one C function; the loader calls it with the running binary's registry.
/// Define it with OFFROAD_PLUGIN(registry) { registry.add(...); } so the ABI tag is recorded too.
#define OFFROAD_PLUGIN(registry_param)                                                      \
  extern "C" const char* offroad_plugin_abi_tag() { return OFFROAD_ABI_TAG; }               \
  extern "C" void offroad_register_controllers(::offroad::ControllerRegistry& registry_param)
