# Plugins for tests/plugin: the example plugin built in-tree, and deliberately broken ones, one per
# error the loader must report. All land in <build>/test_plugins/.
set(OFFROAD_TEST_PLUGIN_DIR ${CMAKE_BINARY_DIR}/test_plugins)

function(offroad_test_plugin name source)
  add_library(${name} MODULE ${source})
  target_link_libraries(${name} PRIVATE offroad_shared)
  set_target_properties(${name} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${OFFROAD_TEST_PLUGIN_DIR})
  add_dependencies(test_plugin ${name})
endfunction()

offroad_test_plugin(pure_pursuit_intree ${PROJECT_SOURCE_DIR}/examples/plugin/pure_pursuit.cc)
offroad_test_plugin(wrong_abi wrong_abi.cc)
offroad_test_plugin(previous_abi previous_abi.cc)
offroad_test_plugin(no_entry_point no_entry_point.cc)
offroad_test_plugin(duplicate_name duplicate_name.cc)
offroad_test_plugin(registers_nothing registers_nothing.cc)
# not a shared library at all, under a plugin's name
file(WRITE ${OFFROAD_TEST_PLUGIN_DIR}/libnot_a_library.so "this is a text file, not an ELF shared object\n")

target_compile_definitions(test_plugin PRIVATE
  OFFROAD_TEST_PLUGIN_DIR="${OFFROAD_TEST_PLUGIN_DIR}"
  OFFROAD_BUILD_DIR="${CMAKE_BINARY_DIR}"
  OFFROAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  OFFROAD_CMAKE_COMMAND="${CMAKE_COMMAND}"
  OFFROAD_CMAKE_GENERATOR="${CMAKE_GENERATOR}"
  OFFROAD_CXX_COMPILER="${CMAKE_CXX_COMPILER}")
# the install test installs this build: everything installed must be built first
add_dependencies(test_plugin offroad_cli)
