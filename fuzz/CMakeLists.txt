# libFuzzer targets: a top-level project of its own that builds offroad-bench as a subproject with
# clang's coverage instrumentation and ASan + UBSan, so the main build (gcc, no libFuzzer) is
# untouched. Use scripts/fuzz.sh, or:
#   CXX=clang++ CC=clang cmake -S fuzz -B build-fuzz -G Ninja && cmake --build build-fuzz -j2
#   build-fuzz/fuzz_suite -runs=1000000 fuzz/corpus/suite
# The same target bodies run under gcc as the ctest test test_fuzz (tests/fuzz/fuzz_replay_test.cc).
cmake_minimum_required(VERSION 3.25)
project(offroad_fuzz LANGUAGES C CXX)

if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "the fuzz targets need clang's libFuzzer: configure with CXX=clang++ CC=clang")
endif()
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

set(OFFROAD_BUILD_TESTS OFF CACHE BOOL "" FORCE)
set(OFFROAD_BUILD_BENCH OFF CACHE BOOL "" FORCE)
# every object of the project gets coverage counters and the sanitizers; only the fuzz binaries
# link libFuzzer's main
set(OFFROAD_FUZZ_FLAGS "-fsanitize=address,undefined,fuzzer-no-link -fno-sanitize-recover=all -fno-omit-frame-pointer")
string(APPEND CMAKE_C_FLAGS " ${OFFROAD_FUZZ_FLAGS}")
string(APPEND CMAKE_CXX_FLAGS " ${OFFROAD_FUZZ_FLAGS}")
string(APPEND CMAKE_SHARED_LINKER_FLAGS " -fsanitize=address,undefined")
string(APPEND CMAKE_EXE_LINKER_FLAGS " -fsanitize=address,undefined")
include(${CMAKE_CURRENT_SOURCE_DIR}/../cmake/OffroadWarnings.cmake)
add_subdirectory(.. offroad)
# UBSan's checks inside the planners' "omp simd" loops keep clang from vectorising them, and clang
# warns that the vectorisation asked for failed (-Wpass-failed); without -fsanitize=undefined it
# vectorises them. Speed is not this build's purpose, so that one warning is off, for those files.
target_compile_options(offroad_planning PRIVATE -Wno-pass-failed)

set(OFFROAD_FUZZ_TARGETS suite terrain_preset controller_config checkpoint episode_records)
foreach(target IN LISTS OFFROAD_FUZZ_TARGETS)
  add_executable(fuzz_${target} ${target}_fuzz.cc)
  target_compile_definitions(fuzz_${target} PRIVATE OFFROAD_LIBFUZZER)
  target_link_libraries(fuzz_${target} PRIVATE offroad)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  set_target_properties(fuzz_${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
endforeach()
