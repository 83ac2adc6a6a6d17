# bench_schema shares the iiwa test scene with the tests (tests/support/iiwa_fixtures.hpp).
foreach(t ${name} ${name}_O2)
  if(TARGET ${t})
    target_include_directories(${t} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  endif()
endforeach()
