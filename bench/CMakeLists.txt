# One Google Benchmark executable per bench/*_bench.cc, linking the whole library; bench_main.cc is
# every one's main().
file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
foreach(source IN LISTS BENCH_SOURCES)
  get_filename_component(bench_name ${source} NAME_WE)
  add_executable(${bench_name} ${source} ${CMAKE_CURRENT_SOURCE_DIR}/bench_main.cc)
  set_target_properties(${bench_name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
  target_link_libraries(${bench_name} PRIVATE offroad benchmark::benchmark)
endforeach()
