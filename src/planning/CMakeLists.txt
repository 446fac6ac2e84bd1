file(GLOB SOURCES CONFIGURE_DEPENDS *.cc)
add_library(offroad_planning OBJECT ${SOURCES})
target_link_libraries(offroad_planning PUBLIC offroad_core)
# the controllers run the PID tracker under the planners' waypoints
if(TARGET offroad_control)
  target_link_libraries(offroad_planning PUBLIC offroad_control)
endif()
