// Python controllers for the command line: `--controller py:module:Callable` (eval, dataset, render) and
// `--plugin py:module:Callable` (every command that takes --plugin, e.g. a table row naming it).
// The binary does not link Python: the first such name loads liboffroad_python.so (src/python/bridge.cc),
// which embeds the interpreter and registers the controller (docs/python.md).
#pragma once

#include <string>

#include "offroad/registry.h"

namespace offroad::cli {

/// Whether `name` names a Python controller ("py:" prefix).
bool is_python_controller(const std::string& name);

/// Registers the Python controller `name` in `registry` unless it is there. The bridge library is
/// $OFFROAD_PYTHON_BRIDGE, else liboffroad_python.so beside the binary (the build tree) or in
/// ../lib (an install). Throws InputError naming what is missing (no bridge: the package was built
/// without Python; no module or callable: Python's message).
void load_python_controller(const std::string& name, ControllerRegistry& registry);

}  // namespace offroad::cli
