offroad_area(render DEPENDS core)
# OSMesa only, never libGL: MuJoCo's GL loader then resolves every GL function through
# OSMesaGetProcAddress, which it finds already loaded in the process.
target_link_libraries(offroad_render PUBLIC mujoco::mujoco
  opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio PkgConfig::OSMESA)
