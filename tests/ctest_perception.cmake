# The detector CLI tests in test_perception.cpp run ${PROJECT_BINARY_DIR}/tools/kinegrad.
if(TARGET kinegrad_cli AND TARGET kg_test_perception)
  add_dependencies(kg_test_perception kinegrad_cli)
endif()
