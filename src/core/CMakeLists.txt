file(GLOB SOURCES CONFIGURE_DEPENDS *.cc)
add_library(offroad_core OBJECT ${SOURCES})
target_include_directories(offroad_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)
target_link_libraries(offroad_core PUBLIC nlohmann_json::nlohmann_json Eigen3::Eigen Threads::Threads)
target_compile_definitions(offroad_core PRIVATE
  OFFROAD_SOURCE_DATA_DIR="${OFFROAD_SOURCE_DATA_DIR}"
  OFFROAD_INSTALL_DATA_DIR="${OFFROAD_INSTALL_DATA_DIR}")
