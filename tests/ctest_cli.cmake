# The CLI tests in test_cli.cpp run the built `kinegrad` binary
# (KINEGRAD_TEST_CLI, set in tests/CMakeLists.txt); make sure it is built first.
if(TARGET kinegrad_cli)
  add_dependencies(kinegrad_tests kinegrad_cli)
  if(TARGET kg_test_cli)
    add_dependencies(kg_test_cli kinegrad_cli)
  endif()
endif()
