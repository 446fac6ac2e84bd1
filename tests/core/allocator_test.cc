#include <gtest/gtest.h>
#include <sys/resource.h>

#include <cstdlib>
#include <vector>

#include "core/allocator.h"

namespace offroad {
namespace {

long minor_faults() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_minflt;
}

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitizedAllocator = true;  // the sanitizers bring their own malloc
#else
constexpr bool kSanitizedAllocator = false;
#endif

// The pattern of a network update: a forward pass keeps four 12 MB activations alive at once, the
// backward pass frees them all, once per step. With glibc's defaults the freed 48 MB at the heap
// top exceed the (dynamic) trim threshold, so every step hands them back to the kernel and faults
// them in again (7 x 12288 pages here); after tune_allocator() only the first step takes pages.
TEST(Allocator, TunedHeapKeepsAnUpdatesTemporariesBetweenSteps) {
  if (kSanitizedAllocator) GTEST_SKIP() << "sanitizer allocator";
#if !defined(__GLIBC__)
  GTEST_SKIP() << "not glibc";
#endif
  const AllocatorSettings settings = tune_allocator();
  ASSERT_TRUE(settings.applied);
  EXPECT_GE(settings.trim_threshold, size_t(256) << 20);
  const size_t floats = size_t(3) << 20;
  const long pages_per_step = static_cast<long>(4 * floats * sizeof(float) / 4096);
  long later_faults = 0;
  for (int step = 0; step < 8; ++step) {
    const long before = minor_faults();
    std::vector<std::vector<float>> activations;
    for (int layer = 0; layer < 4; ++layer) activations.emplace_back(floats, float(step + layer));
    volatile float sink = activations.back()[floats / 2];
    (void)sink;
    if (step > 0) later_faults += minor_faults() - before;
  }
  EXPECT_LT(later_faults, pages_per_step / 10) << "pages per step: " << pages_per_step;
}

TEST(Allocator, EnvironmentVariableKeepsTheCLibrarysDefaults) {
  setenv("OFFROAD_MALLOC_DEFAULTS", "1", 1);
  const AllocatorSettings settings = tune_allocator();
  unsetenv("OFFROAD_MALLOC_DEFAULTS");
  EXPECT_FALSE(settings.applied);
  EXPECT_EQ(settings.mmap_threshold, 0u);
}

}  // namespace
}  // namespace offroad
