offroad_area(core)
target_link_libraries(offroad_core PUBLIC nlohmann_json::nlohmann_json Eigen3::Eigen Threads::Threads)
target_compile_definitions(offroad_core PRIVATE
  OFFROAD_SOURCE_DATA_DIR="${OFFROAD_SOURCE_DATA_DIR}"
  OFFROAD_INSTALL_DATA_DIR="${OFFROAD_INSTALL_DATA_DIR}")
