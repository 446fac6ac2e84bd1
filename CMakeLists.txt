cmake_minimum_required(VERSION 3.25)
# The version and ABI number have one home, include/offroad/version.h, which plugins compile against.
file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/include/offroad/version.h" OFFROAD_VERSION_LINES
     REGEX "^#define OFFROAD_(VERSION_(MAJOR|MINOR|PATCH)|ABI_VERSION) ")
foreach(line IN LISTS OFFROAD_VERSION_LINES)
  string(REGEX MATCH "^#define OFFROAD_([A-Z_]+) ([0-9]+)" _ "${line}")
  set(OFFROAD_${CMAKE_MATCH_1} ${CMAKE_MATCH_2})
endforeach()
project(offroad VERSION ${OFFROAD_VERSION_MAJOR}.${OFFROAD_VERSION_MINOR}.${OFFROAD_VERSION_PATCH} LANGUAGES C CXX)
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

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
# optional: without MPI, --shard and `offroad merge` still split a run across machines
find_package(MPI COMPONENTS CXX QUIET)
if(MPI_CXX_FOUND)
  message(STATUS "MPI found: offroad eval|table run across mpirun ranks")
else()
  message(STATUS "MPI not found: building without mpirun support (--shard and merge still work)")
endif()

include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/OffroadWarnings.cmake)

# Where the installed or in-tree data (models, terrains, scenarios, baselines) lives. An installed
# binary looks in <exe>/../share/offroad first (src/core/paths.cc), so the tree stays relocatable.
set(OFFROAD_DATA_FOLDERS models terrains scenarios baselines)
set(OFFROAD_SOURCE_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}")
set(OFFROAD_INSTALL_DATA_DIR "${CMAKE_INSTALL_PREFIX}/share/offroad")

# One object library per concern (src/<area>/CMakeLists.txt), in data-flow order, all compiled into
# one shared library, liboffroad.so: the CLI, the tests, the benchmarks and every plugin link that
# one copy, so a plugin's ControllerRegistry::add and the pipeline's default_registry() are the same
# functions with the same statics.
# The order is also the layering: an area includes and links only areas before it, those it
# declares in its offroad_area(DEPENDS ...) (cmake/OffroadLayers.cmake; the test layer_order).
set(OFFROAD_AREAS core terrain scenario sim render episode control planning nn rl learning harness pipeline)
include(cmake/OffroadLayers.cmake)
foreach(area IN LISTS OFFROAD_AREAS)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/src/${area}/CMakeLists.txt")
    add_subdirectory(src/${area})
  endif()
endforeach()

add_library(offroad_shared SHARED)
foreach(area IN LISTS OFFROAD_AREAS)
  if(TARGET offroad_${area})
    # linked directly, so each area's objects go into the library exactly once
    target_link_libraries(offroad_shared PRIVATE offroad_${area})
  endif()
endforeach()
# The public face (what find_package(offroad) users get): include/offroad/ and its one dependency.
target_include_directories(offroad_shared PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(offroad_shared PUBLIC nlohmann_json::nlohmann_json)
target_compile_features(offroad_shared PUBLIC cxx_std_20)
set_target_properties(offroad_shared PROPERTIES
  OUTPUT_NAME offroad
  EXPORT_NAME offroad
  VERSION ${PROJECT_VERSION}
  SOVERSION ${OFFROAD_ABI_VERSION}
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
add_library(offroad::offroad ALIAS offroad_shared)

# In-tree consumers (CLI, tests, benchmarks) also see src/ and the third-party libraries the
# internal headers name; linking this never adds a second copy of any object.
add_library(offroad INTERFACE)
target_include_directories(offroad INTERFACE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(offroad INTERFACE offroad_shared mujoco::mujoco Eigen3::Eigen Threads::Threads
  opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio PkgConfig::OSMESA)

# The installed binary finds liboffroad.so relative to itself, wherever the prefix is moved.
file(RELATIVE_PATH OFFROAD_BIN_TO_LIB "/${CMAKE_INSTALL_BINDIR}" "/${CMAKE_INSTALL_LIBDIR}")
add_executable(offroad_cli src/cli/main.cc)
file(GLOB OFFROAD_CLI_SOURCES CONFIGURE_DEPENDS src/cli/*.cc)
target_sources(offroad_cli PRIVATE ${OFFROAD_CLI_SOURCES})
target_link_libraries(offroad_cli PRIVATE offroad CLI11::CLI11)
# src/cli/ is above every area; layer_order checks its includes against these
set(OFFROAD_CHECKED_PROGRAMS cli)
set_property(GLOBAL PROPERTY OFFROAD_DEPENDS_cli core terrain scenario learning harness pipeline)
set_target_properties(offroad_cli PROPERTIES
  OUTPUT_NAME offroad
  EXPORT_NAME cli
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}
  INSTALL_RPATH "$ORIGIN/${OFFROAD_BIN_TO_LIB}")

# The Python package (src/python/, python/offroad/; docs/python.md): built when Python's headers and
# pybind11 are found (Debian: python3-dev, pybind11-dev), skipped with a message otherwise.
option(OFFROAD_BUILD_PYTHON "Build the Python package (needs python3-dev and pybind11-dev)" ON)
if(OFFROAD_BUILD_PYTHON)
  # Debian's interpreter (python3-numpy, python3-pytest are its packages), not one earlier in PATH
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python 3 COMPONENTS Interpreter Development QUIET)
  if(Python_FOUND)
    set(PYBIND11_FINDPYTHON ON)
    find_package(pybind11 2.10 CONFIG QUIET)
  endif()
  if(Python_FOUND AND pybind11_FOUND)
    message(STATUS "Python ${Python_VERSION} and pybind11 ${pybind11_VERSION} found: building the Python package")
    set(OFFROAD_PYTHON_INSTALL_DIR lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/site-packages)
    file(RELATIVE_PATH OFFROAD_PYTHON_TO_LIB "/${OFFROAD_PYTHON_INSTALL_DIR}/offroad" "/${CMAKE_INSTALL_LIBDIR}")
    add_subdirectory(src/python)
    list(APPEND OFFROAD_CHECKED_PROGRAMS python)
    set_property(GLOBAL PROPERTY OFFROAD_DEPENDS_python core scenario sim render learning harness pipeline)
  else()
    message(STATUS "Python headers or pybind11 not found: building without the Python package "
                   "(apt-get install python3-dev pybind11-dev)")
  endif()
endif()

# `cmake --install`: library, public headers, the binary, the data and the CMake package.
set(OFFROAD_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/offroad)
install(TARGETS offroad_shared offroad_cli EXPORT offroadTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/offroad DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
foreach(folder IN LISTS OFFROAD_DATA_FOLDERS)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${folder}")
    install(DIRECTORY ${folder} DESTINATION share/offroad)
  endif()
endforeach()
install(EXPORT offroadTargets NAMESPACE offroad:: DESTINATION ${OFFROAD_CMAKE_DIR})
set(OFFROAD_SHARE_DIR share/offroad)
configure_package_config_file(cmake/offroadConfig.cmake.in ${CMAKE_BINARY_DIR}/offroadConfig.cmake
                              INSTALL_DESTINATION ${OFFROAD_CMAKE_DIR}
                              PATH_VARS OFFROAD_SHARE_DIR)
# 0.x: a minor release may change the API, so only the same major.minor satisfies a request.
write_basic_package_version_file(${CMAKE_BINARY_DIR}/offroadConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/offroadConfig.cmake ${CMAKE_BINARY_DIR}/offroadConfigVersion.cmake
        DESTINATION ${OFFROAD_CMAKE_DIR})

if(OFFROAD_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
  # the Python package's pytest files (skipped, saying why, when Python or a package is missing)
  add_subdirectory(tests/python ${CMAKE_BINARY_DIR}/tests_python)
  # every "<area>/..." include in src/ follows the declared layers
  offroad_write_layers(${CMAKE_BINARY_DIR}/offroad_layers.cmake)
  add_test(NAME layer_order
           COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                   -DLAYERS_FILE=${CMAKE_BINARY_DIR}/offroad_layers.cmake
                   -P ${PROJECT_SOURCE_DIR}/tests/check_layers.cmake)
  # the plugin tests' deliberately broken plugins and the out-of-tree install test
  add_subdirectory(tests/plugin/plugins ${CMAKE_BINARY_DIR}/test_plugins)
endif()

if(OFFROAD_BUILD_BENCH AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt")
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
