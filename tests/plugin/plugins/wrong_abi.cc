// A plugin that claims another ABI: the loader must refuse it before calling its registration.
#include <stdexcept>

#include "offroad/registry.h"

extern "C" const char* offroad_plugin_abi_tag() { return "offroad-abi-0-gcc4"; }
extern "C" void offroad_register_controllers(offroad::ControllerRegistry&) {
  throw std::logic_error("wrong_abi: registration must not be called");
}
