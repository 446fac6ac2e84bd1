file(GLOB SOURCES CONFIGURE_DEPENDS *.cc)
add_library(offroad_harness OBJECT ${SOURCES})
target_link_libraries(offroad_harness PUBLIC offroad_core offroad_terrain offroad_scenario offroad_sim offroad_render
                                             offroad_control offroad_planning)
# MPI is optional: with it, `mpirun -n N offroad eval|table` splits a run across ranks (mpi_shard.cc)
if(MPI_CXX_FOUND)
  target_link_libraries(offroad_harness PUBLIC MPI::MPI_CXX)
  set_source_files_properties(mpi_shard.cc PROPERTIES COMPILE_DEFINITIONS OFFROAD_HAVE_MPI)
endif()
