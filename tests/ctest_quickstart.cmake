# docs/quickstart.md is compiled and run: every ```cpp block of the page must
# appear verbatim (up to indentation), in order, in examples/quickstart.cpp, and
# that program must run and exit 0 (it checks its own numbers).
add_test(NAME quickstart_doc_matches_example
  COMMAND ${CMAKE_COMMAND}
    -DDOC=${PROJECT_SOURCE_DIR}/docs/quickstart.md
    -DSOURCE=${PROJECT_SOURCE_DIR}/examples/quickstart.cpp
    -P ${CMAKE_CURRENT_SOURCE_DIR}/support/check_doc_blocks.cmake)
if(KINEGRAD_HAVE_URDF)
  if(TARGET quickstart)
    set(_kg_quickstart quickstart)
  else()
    # Examples not configured: build the quick start for the test suite alone.
    add_executable(kg_quickstart ${PROJECT_SOURCE_DIR}/examples/quickstart.cpp)
    target_link_libraries(kg_quickstart PRIVATE kinegrad::urdf kinegrad_project_flags)
    set(_kg_quickstart kg_quickstart)
  endif()
  add_test(NAME quickstart_runs
    COMMAND ${_kg_quickstart} ${PROJECT_SOURCE_DIR}/data/robots/iiwa14.urdf)
  set_tests_properties(quickstart_runs PROPERTIES PASS_REGULAR_EXPRESSION "quickstart: OK"
                       FAIL_REGULAR_EXPRESSION "FAIL:")
endif()
