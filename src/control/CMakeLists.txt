file(GLOB SOURCES CONFIGURE_DEPENDS *.cc)
add_library(offroad_control OBJECT ${SOURCES})
target_link_libraries(offroad_control PUBLIC offroad_core)
