# The Python package (docs/python.md): `offroad._offroad`, the compiled module (pybind11), and
# liboffroad_python.so, the bridge the `offroad` binary loads for py:module:Callable controllers.
# Not an area of liboffroad.so: like src/cli/ it sits above every area and links the library;
# layer_order checks its includes against OFFROAD_DEPENDS_python (the top CMakeLists.txt).
set(OFFROAD_PYTHON_COMMON env_spec.cc gym_env.cc gym_vec_env.cc python_controller.cc)
add_library(offroad_python_common OBJECT ${OFFROAD_PYTHON_COMMON})
target_link_libraries(offroad_python_common PUBLIC offroad pybind11::headers Python::Module)
target_include_directories(offroad_python_common PUBLIC ${PROJECT_SOURCE_DIR}/src)

# The package folder in the build tree, importable with PYTHONPATH=<build>/python
set(OFFROAD_PYTHON_BUILD_DIR ${CMAKE_BINARY_DIR}/python/offroad)
pybind11_add_module(offroad_python_module MODULE NO_EXTRAS module.cc)
target_link_libraries(offroad_python_module PRIVATE offroad_python_common)
set_target_properties(offroad_python_module PROPERTIES
  OUTPUT_NAME _offroad
  LIBRARY_OUTPUT_DIRECTORY ${OFFROAD_PYTHON_BUILD_DIR}
  BUILD_RPATH "${CMAKE_BINARY_DIR}"
  INSTALL_RPATH "$ORIGIN/${OFFROAD_PYTHON_TO_LIB}")
file(GLOB OFFROAD_PYTHON_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/python/offroad/*.py)
foreach(file IN LISTS OFFROAD_PYTHON_SOURCES)
  get_filename_component(name ${file} NAME)
  # copied (not linked) so the build tree is a complete package; rebuilt when the source changes
  configure_file(${file} ${OFFROAD_PYTHON_BUILD_DIR}/${name} COPYONLY)
endforeach()

add_library(offroad_python_bridge SHARED bridge.cc)
target_link_libraries(offroad_python_bridge PRIVATE offroad_python_common pybind11::embed)
set_target_properties(offroad_python_bridge PROPERTIES
  OUTPUT_NAME offroad_python
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}
  INSTALL_RPATH "$ORIGIN")

install(TARGETS offroad_python_bridge LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS offroad_python_module LIBRARY DESTINATION ${OFFROAD_PYTHON_INSTALL_DIR}/offroad)
install(FILES ${OFFROAD_PYTHON_SOURCES} DESTINATION ${OFFROAD_PYTHON_INSTALL_DIR}/offroad)
# pybind11's types are hidden in the module; the common objects and the bridge match it (the bridge
# exports its one entry point explicitly)
set_target_properties(offroad_python_common offroad_python_bridge PROPERTIES CXX_VISIBILITY_PRESET hidden)
