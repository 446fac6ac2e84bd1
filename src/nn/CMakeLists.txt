# The network library: layers, distributions, optimiser, normaliser, checkpoint format.
offroad_area(nn DEPENDS core)

# Checkpoints record the source revision; taken at configure time (re-run cmake to refresh it).
execute_process(COMMAND git describe --always --dirty
                WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                OUTPUT_VARIABLE OFFROAD_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT OFFROAD_GIT_REVISION)
  set(OFFROAD_GIT_REVISION "unknown")
endif()
set_source_files_properties(checkpoint.cc PROPERTIES
                            COMPILE_DEFINITIONS "OFFROAD_GIT_REVISION=\"${OFFROAD_GIT_REVISION}\"")
