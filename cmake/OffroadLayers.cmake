# The layers of src/ (issue 15). OFFROAD_AREAS (the top CMakeLists.txt) is the order: an area may
# include and link only areas before it, and only those it declares with offroad_area(DEPENDS ...).
# Each area is one OBJECT library, offroad_<area>, that links exactly its declared areas and sees,
# through its own include folder (<build>/layers/<area>/, one link per visible area to src/<area>),
# only itself and what its declared areas see in turn: an include of any other area does not
# compile. tests/check_layers.cmake (the ctest test `layer_order`) checks the exact rule, that every
# "<area>/..." include is of the area itself or one it declares.
#
# include/offroad/ (the public API, implemented in core) is visible to every area.

# offroad_area(<area> DEPENDS <area>...): declares src/<area>/'s library from its *.cc files.
function(offroad_area area)
  cmake_parse_arguments(PARSE_ARGV 1 ARG "" "" "DEPENDS")
  list(FIND OFFROAD_AREAS ${area} self)
  if(self LESS 0)
    message(FATAL_ERROR "offroad_area(${area}): not in OFFROAD_AREAS (${OFFROAD_AREAS})")
  endif()
  set(visible ${area})
  foreach(dep IN LISTS ARG_DEPENDS)
    list(FIND OFFROAD_AREAS ${dep} at)
    if(at LESS 0 OR NOT at LESS self)
      message(FATAL_ERROR "src/${area} depends on ${dep}, which is not below it in OFFROAD_AREAS "
                          "(${OFFROAD_AREAS})")
    endif()
    get_property(below GLOBAL PROPERTY OFFROAD_VISIBLE_${dep})
    list(APPEND visible ${below})
  endforeach()
  list(REMOVE_DUPLICATES visible)
  set_property(GLOBAL PROPERTY OFFROAD_DEPENDS_${area} ${ARG_DEPENDS})
  set_property(GLOBAL PROPERTY OFFROAD_VISIBLE_${area} ${visible})

  set(view ${CMAKE_BINARY_DIR}/layers/${area})
  file(REMOVE_RECURSE ${view})
  file(MAKE_DIRECTORY ${view})
  foreach(a IN LISTS visible)
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/src/${a} ${view}/${a} SYMBOLIC)
  endforeach()

  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
  add_library(offroad_${area} OBJECT ${sources})
  target_include_directories(offroad_${area}
    PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    PRIVATE ${view})
  foreach(dep IN LISTS ARG_DEPENDS)
    target_link_libraries(offroad_${area} PUBLIC offroad_${dep})
  endforeach()
endfunction()

# offroad_write_layers(<file>): the declared order and dependencies, for tests/check_layers.cmake.
function(offroad_write_layers file)
  set(text "set(OFFROAD_AREAS ${OFFROAD_AREAS})\n")
  foreach(area IN LISTS OFFROAD_AREAS OFFROAD_CHECKED_PROGRAMS)
    get_property(deps GLOBAL PROPERTY OFFROAD_DEPENDS_${area})
    string(APPEND text "set(OFFROAD_DEPENDS_${area} ${deps})\n")
  endforeach()
  string(APPEND text "set(OFFROAD_CHECKED ${OFFROAD_AREAS} ${OFFROAD_CHECKED_PROGRAMS})\n")
  file(GENERATE OUTPUT ${file} CONTENT "${text}")
endfunction()
