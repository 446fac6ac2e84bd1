offroad_area(sim DEPENDS core terrain)
target_link_libraries(offroad_sim PUBLIC mujoco::mujoco)
