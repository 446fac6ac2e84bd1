#pragma once

#include <cstddef>

namespace offroad {

/// What tune_allocator() set: the heap sizes below which memory stays in the process.
struct AllocatorSettings {
  size_t mmap_threshold = 0;  ///< allocations at least this big are mmapped (0: not changed)
  size_t trim_threshold = 0;  ///< free memory at the top of a heap beyond this goes back to the OS
  bool applied = false;       ///< false with OFFROAD_MALLOC_DEFAULTS=1 or without glibc's mallopt
};

/// Keeps the network updates' large temporaries (tens of MB per minibatch: im2col buffers and
/// activations of the camera encoder) in the heap instead of returning them to the kernel after
/// every step. With glibc's defaults the heap top is trimmed and regrown each minibatch whenever a
/// long-lived allocation does not happen to pin it: every step then faults in ~20 MB of fresh zeroed
/// pages (PPO+BC's committed run: 188 M minor faults, 21 of its 79 CPU minutes in the kernel).
/// Process-wide; the `offroad` command and the benchmarks call it first. Idempotent. With the
/// environment variable OFFROAD_MALLOC_DEFAULTS=1 it changes nothing (to compare, or for a user's
/// own allocator settings).
AllocatorSettings tune_allocator();

}  // namespace offroad
