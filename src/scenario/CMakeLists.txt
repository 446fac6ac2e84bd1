file(GLOB SOURCES CONFIGURE_DEPENDS *.cc)
add_library(offroad_scenario OBJECT ${SOURCES})
target_link_libraries(offroad_scenario PUBLIC offroad_core offroad_terrain)
