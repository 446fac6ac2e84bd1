// offroad-bench version and ABI tag.
//
// A plugin records the ABI tag it was compiled against (see registry.h); the loader refuses a plugin
// whose tag differs from the running binary's, because the Controller vtable, the Observation layout
// or the standard library may differ.
#pragma once

#define OFFROAD_VERSION_MAJOR 0
#define OFFROAD_VERSION_MINOR 1
#define OFFROAD_VERSION_PATCH 0
#define OFFROAD_VERSION_STRING "0.1.0"

// Bumped whenever a public type's layout or a virtual interface changes: a plugin built against
// another Controller vtable would call the wrong function through it.
#define OFFROAD_ABI_VERSION 2
#define OFFROAD_ABI_TAG "offroad-abi-" OFFROAD_ABI_STRINGIFY(OFFROAD_ABI_VERSION) "-gcc" OFFROAD_ABI_STRINGIFY(__GNUC__)
#define OFFROAD_ABI_STRINGIFY_(x) #x
#define OFFROAD_ABI_STRINGIFY(x) OFFROAD_ABI_STRINGIFY_(x)

namespace offroad {

/// The semantic version of the library, e.g. "0.1.0".
inline constexpr const char* kVersion = OFFROAD_VERSION_STRING;
/// The ABI tag that plugins must match exactly.
inline constexpr const char* kAbiTag = OFFROAD_ABI_TAG;

}  // namespace offroad
