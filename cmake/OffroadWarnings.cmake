# The warnings every target of the project is built with, included by the top-level CMakeLists.txt
# and, first, by fuzz/CMakeLists.txt, so the fuzz targets (clang) get them too. Global guard: the
# fuzz build's directory options already reach the project it adds as a subdirectory.
include_guard(GLOBAL)
# Off by default so a newer compiler's new warning never stops a user's build; .ci/run turns it on,
# so a warning that comes in with a change fails CI.
option(OFFROAD_WERROR "Treat compiler warnings as errors" OFF)
add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(OFFROAD_WERROR)
  add_compile_options(-Werror)
endif()
