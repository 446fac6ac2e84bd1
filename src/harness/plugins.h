// Controller plugins: shared libraries that register controllers through one exported entry point
// (OFFROAD_PLUGIN in include/offroad/registry.h).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "offroad/registry.h"

namespace offroad {

/// Loads one plugin and adds its controllers to `registry`, each with origin = the file. Throws
/// InputError naming the file when it cannot be loaded, lacks the entry point, was built against
/// another ABI, registers nothing, or registers a name that is already taken.
void load_plugin(const std::string& file, ControllerRegistry& registry);

/// A plugin this process loaded: what run.json records, so a resume can say what to pass.
struct LoadedPlugin {
  std::string path;                      ///< absolute
  std::string abi_tag;                   ///< the tag it was built against
  std::string fnv1a64;                   ///< of the file's bytes: which build of it
  std::vector<std::string> controllers;  ///< the names it registered
};

/// Every plugin loaded so far, in load order.
std::vector<LoadedPlugin> loaded_plugins();

/// Throws InputError when `controller` is not in `registry`: naming the plugin that provided it if
/// `recorded_plugins` (a run file's "run"."plugins") lists one, so the message says what --plugin to
/// pass to continue the run recorded in `run_file`.
void require_recorded_controller(const std::string& controller, const ControllerRegistry& registry,
                                 const nlohmann::json& recorded_plugins, const std::string& run_file);

/// The plugins named by $OFFROAD_PLUGIN_PATH: a colon-separated list of .so files or folders (every
/// lib*.so in a folder), in order.
std::vector<std::string> plugins_from_environment();

}  // namespace offroad
