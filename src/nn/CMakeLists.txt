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

# The fast path's products (nn/gemm.cc): OpenBLAS through cblas_sgemm (Debian's libopenblas-dev),
# never EIGEN_USE_BLAS, which would change Eigen's products in every translation unit.
# Debian's own variant folders first: the plain cblas.h may be the reference BLAS's alternative.
find_path(OFFROAD_OPENBLAS_INCLUDE_DIR cblas.h
          PATHS /usr/include/x86_64-linux-gnu/openblas-pthread /usr/include/openblas NO_DEFAULT_PATH)
find_path(OFFROAD_OPENBLAS_INCLUDE_DIR openblas_config.h PATH_SUFFIXES openblas)
find_library(OFFROAD_OPENBLAS_LIBRARY NAMES openblas PATHS /usr/lib/x86_64-linux-gnu/openblas-pthread NO_DEFAULT_PATH)
find_library(OFFROAD_OPENBLAS_LIBRARY NAMES openblas)
if(NOT OFFROAD_OPENBLAS_INCLUDE_DIR OR NOT OFFROAD_OPENBLAS_LIBRARY)
  message(FATAL_ERROR "OpenBLAS not found: apt-get install libopenblas-dev (./run.sh installs it)")
endif()
target_include_directories(offroad_nn PRIVATE ${OFFROAD_OPENBLAS_INCLUDE_DIR})
target_link_libraries(offroad_nn PUBLIC ${OFFROAD_OPENBLAS_LIBRARY})
