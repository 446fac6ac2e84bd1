#include "core/allocator.h"

#include <cstdlib>
#include <cstring>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace offroad {

AllocatorSettings tune_allocator() {
  AllocatorSettings s;
  const char* defaults = std::getenv("OFFROAD_MALLOC_DEFAULTS");
  if (defaults && std::strcmp(defaults, "1") == 0) return s;
#if defined(__GLIBC__)
  // 32 MB is glibc's largest mmap threshold on 64-bit (setting it also stops the dynamic
  // adjustment, which is what otherwise moves it); the trim threshold keeps up to 1 GB of freed
  // heap top, far above one update's working set and below the trainings' 4-5 GB peak.
  s.mmap_threshold = size_t(32) << 20;
  s.trim_threshold = size_t(1) << 30;
  s.applied = mallopt(M_MMAP_THRESHOLD, static_cast<int>(s.mmap_threshold)) == 1 &&
              mallopt(M_TRIM_THRESHOLD, static_cast<int>(s.trim_threshold)) == 1;
#endif
  return s;
}

}  // namespace offroad
