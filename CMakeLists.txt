cmake_minimum_required(VERSION 3.25)
project(offroad VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(OFFROAD_BUILD_TESTS "Build the test suite" ON)
option(OFFROAD_BUILD_BENCH "Build the benchmarks" ON)

find_package(Threads REQUIRED)
find_package(mujoco REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)

# Where the installed or in-tree data (models, terrains, scenarios, baselines) lives.
set(OFFROAD_SOURCE_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}")
set(OFFROAD_INSTALL_DATA_DIR "${CMAKE_INSTALL_PREFIX}/share/offroad")

# One static library per concern (src/<area>/CMakeLists.txt), in data-flow order;
# `offroad` is the umbrella that the CLI, tests and benchmarks link.
set(OFFROAD_AREAS core terrain scenario sim render control planning learning harness)
foreach(area IN LISTS OFFROAD_AREAS)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/src/${area}/CMakeLists.txt")
    add_subdirectory(src/${area})
  endif()
endforeach()

add_library(offroad INTERFACE)
foreach(area IN LISTS OFFROAD_AREAS)
  if(TARGET offroad_${area})
    target_link_libraries(offroad INTERFACE offroad_${area})
  endif()
endforeach()

add_executable(offroad_cli src/cli/main.cc)
file(GLOB OFFROAD_CLI_SOURCES CONFIGURE_DEPENDS src/cli/*.cc)
target_sources(offroad_cli PRIVATE ${OFFROAD_CLI_SOURCES})
target_link_libraries(offroad_cli PRIVATE offroad CLI11::CLI11)
set_target_properties(offroad_cli PROPERTIES OUTPUT_NAME offroad RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

if(OFFROAD_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()

if(OFFROAD_BUILD_BENCH AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt")
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
