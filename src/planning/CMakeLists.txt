file(GLOB SOURCES CONFIGURE_DEPENDS *.cc)
add_library(offroad_planning OBJECT ${SOURCES})
target_link_libraries(offroad_planning PUBLIC offroad_core)
# The rollout and noise loops are written to be vectorised (baseline x86-64 SSE2, no -march): the
# "omp simd" pragmas need -fopenmp-simd (pragmas only, no OpenMP runtime), and sqrt and the
# branch-free selects vectorise only without errno and trap semantics. None of these flags changes a
# computed value.
target_compile_options(offroad_planning PRIVATE -fopenmp-simd -fno-math-errno -fno-trapping-math)
# the controllers run the PID tracker under the planners' waypoints
if(TARGET offroad_control)
  target_link_libraries(offroad_planning PUBLIC offroad_control)
endif()
