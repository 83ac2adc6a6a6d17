# The CLI tests in test_urdf.cpp run the built `kinegrad` binary
# (${PROJECT_BINARY_DIR}/tools/kinegrad); make sure it is built first.
if(TARGET kinegrad_cli)
  add_dependencies(kinegrad_tests kinegrad_cli)
  if(TARGET kg_test_urdf)
    add_dependencies(kg_test_urdf kinegrad_cli)
  endif()
endif()
