// A plugin with a valid entry point that registers no controller.
#include "offroad/registry.h"

OFFROAD_PLUGIN(registry) { (void)registry; }
