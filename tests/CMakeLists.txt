# One test executable per area: tests/<area>/*_test.cc links offroad and GTest.
file(GLOB TEST_AREAS LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(area IN LISTS TEST_AREAS)
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${area})
    file(GLOB AREA_TESTS CONFIGURE_DEPENDS ${area}/*_test.cc)
    if(AREA_TESTS)
      add_executable(test_${area} ${AREA_TESTS})
      set_target_properties(test_${area} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
      target_link_libraries(test_${area} PRIVATE offroad GTest::gtest_main)
      target_compile_definitions(test_${area} PRIVATE OFFROAD_BINARY="$<TARGET_FILE:offroad_cli>"
                                 OFFROAD_TEST_TMP="${CMAKE_BINARY_DIR}/test_tmp"
                                 OFFROAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
      gtest_discover_tests(test_${area} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} DISCOVERY_TIMEOUT 60
                           PROPERTIES ENVIRONMENT "OFFROAD_DATA_DIR=${PROJECT_SOURCE_DIR}")
    endif()
  endif()
endforeach()
