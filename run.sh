#!/usr/bin/env bash
# offroad-bench entry point.
#   ./run.sh build            install missing Debian packages, configure and build everything into build/
#   ./run.sh test             build everything, then the whole test suite (ctest)
#   ./run.sh table [ARGS...]  build the CLI only, then the main job: the comparison table on the bundled
#                             suites, into out/table/ (git ignores it; --out results/ refreshes the committed one):
#                             by default (--suites default) the paper view for every row and the large held-out
#                             view for pid, tadpo, dagger and ppo (~32 min on 2 cores); the rest of the large
#                             view: ./run.sh table --suites large --out out/table-large (~75 min; docs/metrics.md)
#   ./run.sh offroad ARGS...  build the CLI only, then run it with ARGS
# OFFROAD_WERROR=ON (set by .ci/run) makes every compiler warning an error.
set -euo pipefail
cd "$(dirname "$0")"

PACKAGES=(cmake ninja-build g++ pkg-config libmujoco-dev libqhull-dev libeigen3-dev libosmesa6-dev libopencv-dev
          nlohmann-json3-dev libcli11-dev libopenblas-dev libgtest-dev libgmock-dev libbenchmark-dev ffmpeg libopenmpi-dev openmpi-bin
          python3-dev pybind11-dev python3-numpy python3-pytest)
# The Python examples' PyTorch (python3-torch, ~30 packages, several hundred MB) is not installed
# here: nothing builds or tests with it (docs/python.md, "Examples").

install_packages() {
  local missing=()
  for p in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  if [ "$(id -u)" -ne 0 ]; then
    echo "offroad: missing packages; run as root:" >&2
    echo "  apt-get update && apt-get install -y ${missing[*]}" >&2
    exit 1
  fi
  echo "offroad: installing ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
}

# build [TARGET...]: configure build/ once (tests and benchmarks stay configured, so a later
# `./run.sh test` reuses what `./run.sh table` built), then build TARGETs, or everything.
build() {
  install_packages
  local werror=()
  [ -n "${OFFROAD_WERROR:-}" ] && werror=(-DOFFROAD_WERROR="$OFFROAD_WERROR")
  if [ ! -f build/build.ninja ] || [ ${#werror[@]} -gt 0 ]; then
    cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release "${werror[@]}" >/dev/null
  fi
  local targets=()
  [ $# -gt 0 ] && targets=(--target "$@")
  cmake --build build -j "$(nproc)" "${targets[@]}"
}

cmd="${1:-table}"
[ $# -gt 0 ] && shift
case "$cmd" in
  build) build ;;
  test)
    build
    cd build && ctest --output-on-failure -j "$(nproc)" "$@"
    ;;
  table)
    build offroad_cli
    ./build/offroad table "$@"
    ;;
  offroad)
    build offroad_cli
    ./build/offroad "$@"
    ;;
  *)
    echo "usage: ./run.sh build|test|table [ARGS...]|offroad ARGS..." >&2
    exit 2
    ;;
esac
