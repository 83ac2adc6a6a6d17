# The CLI tests in test_urdf.cpp run the built `kinegrad` binary
# (${PROJECT_BINARY_DIR}/tools/kinegrad); make sure it is built first.
if(TARGET kinegrad_cli)
  add_dependencies(kinegrad_tests kinegrad_cli)
  foreach(t kg_test_urdf kg_test_urdf_real)
    if(TARGET ${t})
      add_dependencies(${t} kinegrad_cli)
    endif()
  endforeach()
endif()
