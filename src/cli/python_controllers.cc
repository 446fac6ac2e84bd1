#include "cli/python_controllers.h"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <vector>

#include "offroad/error.h"

namespace offroad::cli {

namespace fs = std::filesystem;

namespace {

using RegisterFunction = void (*)(ControllerRegistry&, const std::string&);

RegisterFunction bridge() {
  static RegisterFunction function = nullptr;
  if (function) return function;
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("OFFROAD_PYTHON_BRIDGE"); env && *env) {
    candidates.push_back(env);
  } else {
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) {
      candidates.push_back(exe.parent_path() / "liboffroad_python.so");
      candidates.push_back(exe.parent_path().parent_path() / "lib" / "liboffroad_python.so");
    }
  }
  std::string tried;
  for (const fs::path& file : candidates) {
    tried += (tried.empty() ? "" : ", ") + file.string();
    if (!fs::exists(file)) continue;
    // global: the Python extension modules a policy imports (numpy's) resolve libpython through it
    void* handle = dlopen(file.c_str(), RTLD_NOW | RTLD_GLOBAL);
    if (!handle) throw InputError("cannot load the Python bridge " + file.string() + ": " + dlerror());
    function = reinterpret_cast<RegisterFunction>(dlsym(handle, "offroad_python_register"));
    if (!function) throw InputError(file.string() + " has no offroad_python_register: not the Python bridge");
    return function;
  }
  throw InputError("Python controllers need liboffroad_python.so (built when python3-dev and pybind11-dev are "
                   "installed; set OFFROAD_PYTHON_BRIDGE to its path); not found at " + tried);
}

}  // namespace

bool is_python_controller(const std::string& name) { return name.rfind("py:", 0) == 0; }

void load_python_controller(const std::string& name, ControllerRegistry& registry) {
  if (registry.contains(name)) return;
  bridge()(registry, name);
}

}  // namespace offroad::cli
