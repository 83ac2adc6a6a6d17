# The layer check (cmake/check_layers.cmake): every header includes only lower
# layers. A second test runs it on a fixture with one upward include and
# expects it to fail, so the check itself cannot silently pass everything.
add_test(NAME layers_point_down
         COMMAND ${CMAKE_COMMAND} -DKINEGRAD_INCLUDE_DIR=${PROJECT_SOURCE_DIR}/include
                 -P ${PROJECT_SOURCE_DIR}/cmake/check_layers.cmake)

set(_kg_layer_fixture ${CMAKE_CURRENT_BINARY_DIR}/layer_fixture)
file(WRITE ${_kg_layer_fixture}/kinegrad/kinematics/model.hpp "#pragma once\n#include \"kinegrad/errors.hpp\"\n")
file(WRITE ${_kg_layer_fixture}/kinegrad/errors.hpp "#pragma once\n")
file(WRITE ${_kg_layer_fixture}/kinegrad/scene/scene.hpp "#pragma once\n#include \"kinegrad/kinematics/model.hpp\"\n")
file(WRITE ${_kg_layer_fixture}/kinegrad/kinematics/upward.hpp "#pragma once\n#include \"kinegrad/scene/scene.hpp\"\n")
add_test(NAME layers_check_catches_an_upward_include
         COMMAND ${CMAKE_COMMAND} -DKINEGRAD_INCLUDE_DIR=${_kg_layer_fixture}
                 -P ${PROJECT_SOURCE_DIR}/cmake/check_layers.cmake)
set_tests_properties(layers_check_catches_an_upward_include PROPERTIES
  PASS_REGULAR_EXPRESSION "kinematics/upward.hpp \\(layer 3, kinematics\\) includes kinegrad/scene/scene.hpp")
