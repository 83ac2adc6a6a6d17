# Installs kinegrad into a scratch prefix and builds examples/consumer against it
# with find_package(kinegrad CONFIG REQUIRED).
add_test(NAME install_and_find_package
  COMMAND ${CMAKE_COMMAND}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DWORK_DIR=${PROJECT_BINARY_DIR}/install_test
    -DGENERATOR=${CMAKE_GENERATOR}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/support/install_consumer_test.cmake)
# Alone under `ctest -j`: it configures, builds and installs a second copy of the project.
set_tests_properties(install_and_find_package PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)
