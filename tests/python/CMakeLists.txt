# The Python package's pytest files, one ctest test each (python_<file>). Without the package (no
# python3-dev / pybind11-dev) or without numpy / pytest, each is skipped and says why (exit 77).
file(GLOB OFFROAD_PYTEST_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.py)
foreach(file IN LISTS OFFROAD_PYTEST_FILES)
  get_filename_component(stem ${file} NAME_WE)
  string(REGEX REPLACE "^test_" "python_" name ${stem})
  if(TARGET offroad_python_module)
    add_test(NAME ${name} COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/run_pytest.py ${file}
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(${name} PROPERTIES
      SKIP_RETURN_CODE 77
      TIMEOUT 1500
      ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;OFFROAD_DATA_DIR=${PROJECT_SOURCE_DIR};OFFROAD_BINARY=$<TARGET_FILE:offroad_cli>;OFFROAD_TEST_TMP=${CMAKE_BINARY_DIR}/test_tmp;LP_NUM_THREADS=0")
  else()
    add_test(NAME ${name} COMMAND sh -c "echo 'skipped: the Python package was not built (install python3-dev and pybind11-dev, then reconfigure)'; exit 77")
    set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77)
  endif()
endforeach()
