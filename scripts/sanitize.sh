#!/usr/bin/env bash
# Builds and runs the tests under a sanitizer, with the presets of CMakePresets.json:
#   scripts/sanitize.sh asan [CTEST_ARGS...]  the whole suite under AddressSanitizer + UBSan (build-asan/)
#   scripts/sanitize.sh tsan [CTEST_ARGS...]  test_harness and test_core under ThreadSanitizer (build-tsan/)
# Any report fails the run (halt_on_error); suppressions for third-party code only are in
# scripts/sanitizers/*.supp. Prints the wall-clock time of each phase.
set -euo pipefail
cd "$(dirname "$0")/.."

preset="${1:-}"
case "$preset" in
  asan | tsan) shift ;;
  *)
    echo "usage: scripts/sanitize.sh asan|tsan [CTEST_ARGS...]" >&2
    exit 2
    ;;
esac

phase() {
  local name="$1" start
  shift
  start=$(date +%s)
  "$@"
  echo "sanitize.sh $preset: $name took $(($(date +%s) - start)) s" >&2
}

phase configure cmake --preset "$preset" >/dev/null
phase build cmake --build --preset "$preset"
phase test ctest --preset "$preset" "$@"
