file(GLOB SOURCES CONFIGURE_DEPENDS *.cc)
add_library(offroad_terrain OBJECT ${SOURCES})
target_link_libraries(offroad_terrain PUBLIC offroad_core PRIVATE opencv_core opencv_imgproc opencv_imgcodecs)
