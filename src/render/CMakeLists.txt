file(GLOB SOURCES CONFIGURE_DEPENDS *.cc)
add_library(offroad_render OBJECT ${SOURCES})
target_include_directories(offroad_render PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)
# OSMesa only, never libGL: MuJoCo's GL loader then resolves every GL function through
# OSMesaGetProcAddress, which it finds already loaded in the process.
target_link_libraries(offroad_render PUBLIC offroad_core mujoco::mujoco
  opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio PkgConfig::OSMESA)
