# The detector CLI tests in test_perception_cli.cpp run ${PROJECT_BINARY_DIR}/tools/kinegrad.
if(TARGET kinegrad_cli AND TARGET kg_test_perception_cli)
  add_dependencies(kg_test_perception_cli kinegrad_cli)
endif()
