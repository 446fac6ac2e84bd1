// The main() of every benchmark executable: the process settings of the `offroad` command first, so
// the figures are those of a real run.
#include <benchmark/benchmark.h>

#include <cstdlib>

#include "core/allocator.h"

int main(int argc, char** argv) {
  // llvmpipe rasterises in the calling thread (docs/rendering.md); a user's own setting wins
  setenv("LP_NUM_THREADS", "0", 0);
  offroad::tune_allocator();  // docs/learning.md, "Allocator"
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
