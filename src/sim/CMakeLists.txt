file(GLOB SOURCES CONFIGURE_DEPENDS *.cc)
add_library(offroad_sim OBJECT ${SOURCES})
target_link_libraries(offroad_sim PUBLIC offroad_core mujoco::mujoco)
