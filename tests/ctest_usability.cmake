# q's scalar must be the model's: a mismatch is a compile error in plain words
# (kinematics/forward_kinematics.hpp, detail::checkScalarsAgree). The script
# compiles small programs syntax-only: the matching one must compile, the two
# mismatches must fail with the message.
get_target_property(_kg_eigen_includes Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
add_test(NAME scalar_mismatch_is_a_clear_error
  COMMAND ${CMAKE_COMMAND}
    -DCXX=${CMAKE_CXX_COMPILER}
    -DINCLUDE_DIR=${PROJECT_SOURCE_DIR}/include
    "-DEIGEN_DIRS=${_kg_eigen_includes}"
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/scalar_mismatch
    -P ${CMAKE_CURRENT_SOURCE_DIR}/support/expect_scalar_mismatch_error.cmake)
set_tests_properties(scalar_mismatch_is_a_clear_error PROPERTIES TIMEOUT 300)
