// What every fuzz target shares. A target is one function, `int fuzz_one(const uint8_t*, size_t)`,
// in its own namespace offroad::fuzz::<target>, so that the libFuzzer binaries (fuzz/CMakeLists.txt,
// clang only) and the gcc replay test (tests/fuzz/fuzz_replay_test.cc, part of ctest) run the same
// body. The contract it checks: every input either parses or fails with offroad::InputError; any
// other exception escapes fuzz_one (a crash under libFuzzer, a failed test in the replay).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace offroad::fuzz {

inline std::string text_of(const uint8_t* data, size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

}  // namespace offroad::fuzz

// Only the libFuzzer build defines OFFROAD_LIBFUZZER: there each target file is its own binary.
#ifdef OFFROAD_LIBFUZZER
#define OFFROAD_FUZZ_ENTRY(target)                                                  \
  extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {         \
    return ::offroad::fuzz::target::fuzz_one(data, size);                           \
  }
#else
#define OFFROAD_FUZZ_ENTRY(target)
#endif
