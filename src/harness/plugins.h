// Controller plugins: shared libraries that register controllers through one exported entry point
// (OFFROAD_PLUGIN in include/offroad/registry.h).
#pragma once

#include <string>
#include <vector>

#include "offroad/registry.h"

namespace offroad {

/// Loads one plugin and adds its controllers to `registry`, each with origin = the file. Throws
/// InputError naming the file when it cannot be loaded, lacks the entry point, was built against
/// another ABI, registers nothing, or registers a name that is already taken.
void load_plugin(const std::string& file, ControllerRegistry& registry);

/// The plugins named by $OFFROAD_PLUGIN_PATH: a colon-separated list of .so files or folders (every
/// lib*.so in a folder), in order.
std::vector<std::string> plugins_from_environment();

}  // namespace offroad
