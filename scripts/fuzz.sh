#!/usr/bin/env bash
# Coverage-guided fuzzing of every file reader with libFuzzer (clang; fuzz/CMakeLists.txt builds
# offroad-bench as a subproject with ASan + UBSan into build-fuzz/):
#   scripts/fuzz.sh                     every target, 1,000,000 executions each
#   scripts/fuzz.sh suite checkpoint    only these targets
#   RUNS=50000 scripts/fuzz.sh          fewer executions
# Targets: suite terrain_preset controller_config checkpoint episode_records. Each run starts from
# the committed seeds in fuzz/corpus/<target>/ and grows a scratch corpus in build-fuzz/corpus/;
# a crashing input is written to build-fuzz/artifacts/ (minimise it with -minimize_crash=1 and add
# it to fuzz/corpus/<target>/ once fixed, so the ctest replay keeps checking it).
# Needs the Debian packages clang and libclang-rt-14-dev (libFuzzer and the sanitizer runtimes).
set -euo pipefail
cd "$(dirname "$0")/.."

RUNS="${RUNS:-1000000}"
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(suite terrain_preset controller_config checkpoint episode_records)

if [ ! -f build-fuzz/build.ninja ]; then
  CC=clang CXX=clang++ cmake -S fuzz -B build-fuzz -G Ninja >/dev/null
fi
cmake --build build-fuzz -j 2 --target "${targets[@]/#/fuzz_}"

mkdir -p build-fuzz/artifacts
export OFFROAD_DATA_DIR="$PWD"
for t in "${targets[@]}"; do
  mkdir -p "build-fuzz/corpus/$t"
  start=$(date +%s)
  # -timeout: no input may take 10 s (a hang is a bug too; any input here takes milliseconds, but a
  # shared, loaded 2-core machine stalls a process for over a second now and then); nor 2 GB of memory
  ./build-fuzz/fuzz_"$t" -runs="$RUNS" -timeout=10 -rss_limit_mb=2048 -max_len=8192 -print_final_stats=1 \
    -artifact_prefix="build-fuzz/artifacts/$t-" "build-fuzz/corpus/$t" "fuzz/corpus/$t" \
    2>"build-fuzz/fuzz_$t.log" || { tail -60 "build-fuzz/fuzz_$t.log" >&2; exit 1; }
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "build-fuzz/fuzz_$t.log")
  echo "fuzz $t: $execs executions in $(($(date +%s) - start)) s, no crash, hang or leak"
done
