// A plugin built by this compiler against the ABI before the current one, when Controller::act was
// the virtual a controller overrode: the loader must refuse it before calling its registration,
// since its vtable has no decide().
#include <stdexcept>

#include "offroad/registry.h"

static_assert(OFFROAD_ABI_VERSION == 2, "previous_abi.cc claims ABI 1: update it with the ABI version");
extern "C" const char* offroad_plugin_abi_tag() { return "offroad-abi-1-gcc" OFFROAD_ABI_STRINGIFY(__GNUC__); }
extern "C" void offroad_register_controllers(offroad::ControllerRegistry&) {
  throw std::logic_error("previous_abi: registration must not be called");
}
