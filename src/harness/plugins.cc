#include "harness/plugins.h"

#include <dlfcn.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <cstdio>
#include <sstream>

#include "core/paths.h"
#include "core/random.h"

#include "offroad/error.h"
#include "offroad/version.h"

namespace offroad {

namespace fs = std::filesystem;

namespace {
std::vector<LoadedPlugin>& registry_of_loaded() {
  static std::vector<LoadedPlugin> plugins;
  return plugins;
}

std::string file_fingerprint(const std::string& file) {
  const uint64_t hash = hash_bytes(read_file(file));
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(hash));
  return text;
}
}  // namespace

void load_plugin(const std::string& file, ControllerRegistry& registry) {
  std::error_code ec;
  if (!fs::exists(file, ec)) throw InputError("plugin " + file + ": no such file");
  // RTLD_LOCAL keeps one plugin's symbols from resolving another's; RTLD_NOW reports missing
  // symbols here rather than in the middle of an episode
  void* handle = dlopen(fs::absolute(file).c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) {
    const char* why = dlerror();
    throw InputError("plugin " + file + ": cannot load: " + (why ? why : "unknown error"));
  }
  using AbiTagFn = const char* (*)();
  using RegisterFn = void (*)(ControllerRegistry&);
  auto abi = reinterpret_cast<AbiTagFn>(dlsym(handle, "offroad_plugin_abi_tag"));
  auto reg = reinterpret_cast<RegisterFn>(dlsym(handle, "offroad_register_controllers"));
  if (!abi || !reg) {
    dlclose(handle);
    throw InputError("plugin " + file +
                     ": missing entry point offroad_register_controllers / offroad_plugin_abi_tag "
                     "(define it with OFFROAD_PLUGIN(registry) from <offroad/registry.h>)");
  }
  const std::string tag = abi();
  if (tag != kAbiTag) {
    dlclose(handle);
    throw InputError("plugin " + file + ": built against ABI \"" + tag + "\", this offroad is \"" + kAbiTag +
                     "\" (" + kVersion + "); rebuild the plugin against this installation");
  }
  ControllerRegistry staged;
  try {
    reg(staged);
  } catch (const std::exception& e) {
    throw InputError("plugin " + file + ": registration failed: " + e.what());
  } catch (...) {
    throw InputError("plugin " + file + ": registration failed with a non-standard exception");
  }
  if (staged.factories().empty()) throw InputError("plugin " + file + ": registered no controllers");
  // every name is checked before any is added, so a refused plugin leaves the registry as it was
  for (const auto& factory : staged.factories())
    if (registry.contains(factory.name))
      throw InputError("plugin " + file + ": controller \"" + factory.name + "\" is already registered by " +
                       registry.factory(factory.name).origin);
  LoadedPlugin loaded{fs::absolute(file).lexically_normal().string(), tag, file_fingerprint(file), {}};
  for (auto factory : staged.factories()) {
    factory.origin = file;
    loaded.controllers.push_back(factory.name);
    registry.add(std::move(factory));
  }
  registry_of_loaded().push_back(std::move(loaded));
  // the handle stays open for the life of the process: its factories and vtables live in it
}

std::vector<LoadedPlugin> loaded_plugins() { return registry_of_loaded(); }

void require_recorded_controller(const std::string& controller, const ControllerRegistry& registry,
                                 const nlohmann::json& recorded_plugins, const std::string& run_file) {
  if (registry.contains(controller)) return;
  if (recorded_plugins.is_array()) {
    for (const auto& plugin : recorded_plugins) {
      if (!plugin.is_object() || !plugin.contains("controllers") || !plugin["controllers"].is_array()) continue;
      for (const auto& name : plugin["controllers"])
        if (name.is_string() && name.get<std::string>() == controller)
          throw InputError(run_file + ": controller \"" + controller + "\" came from the plugin " +
                           plugin.value("path", std::string("?")) + " (fnv1a64 " + plugin.value("fnv1a64", std::string("?")) +
                           "), which is not loaded; continue with --plugin " + plugin.value("path", std::string("?")));
    }
  }
  registry.factory(controller);  // the unknown-controller error, listing the known ones
}

std::vector<std::string> plugins_from_environment() {
  std::vector<std::string> out;
  const char* env = std::getenv("OFFROAD_PLUGIN_PATH");
  if (!env || !*env) return out;
  std::stringstream ss(env);
  std::string entry;
  while (std::getline(ss, entry, ':')) {
    if (entry.empty()) continue;
    std::error_code ec;
    if (fs::is_directory(entry, ec)) {
      std::vector<std::string> found;
      for (const auto& f : fs::directory_iterator(entry, ec)) {
        const std::string name = f.path().filename().string();
        if (f.is_regular_file() && name.rfind("lib", 0) == 0 && f.path().extension() == ".so")
          found.push_back(f.path().string());
      }
      std::sort(found.begin(), found.end());
      out.insert(out.end(), found.begin(), found.end());
    } else {
      out.push_back(entry);
    }
  }
  return out;
}

}  // namespace offroad
