file(GLOB SOURCES CONFIGURE_DEPENDS *.cc)
add_library(offroad_harness OBJECT ${SOURCES})
target_link_libraries(offroad_harness PUBLIC offroad_core offroad_terrain offroad_scenario offroad_sim offroad_render
                                             offroad_control offroad_planning)
