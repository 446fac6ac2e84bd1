file(GLOB SOURCES CONFIGURE_DEPENDS *.cc nn/*.cc)
add_library(offroad_learning OBJECT ${SOURCES})
target_link_libraries(offroad_learning PUBLIC offroad_core offroad_terrain offroad_scenario offroad_sim offroad_render offroad_control offroad_planning
                                              opencv_core opencv_imgproc opencv_imgcodecs)

# Checkpoints record the source revision; taken at configure time (re-run cmake to refresh it).
execute_process(COMMAND git describe --always --dirty
                WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                OUTPUT_VARIABLE OFFROAD_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT OFFROAD_GIT_REVISION)
  set(OFFROAD_GIT_REVISION "unknown")
endif()
set_source_files_properties(nn/checkpoint.cc PROPERTIES
                            COMPILE_DEFINITIONS "OFFROAD_GIT_REVISION=\"${OFFROAD_GIT_REVISION}\"")
