find_package(Catch2 2 REQUIRED)
include(Catch)

# One Catch2 main, compiled once. It is Catch2's code, not ours: it gets the
# sanitizer flags but not our warning flags.
add_library(kinegrad_test_main OBJECT support/catch_main.cpp)
target_link_libraries(kinegrad_test_main PUBLIC Catch2::Catch2)
if(KINEGRAD_SANITIZE)
  target_compile_options(kinegrad_test_main PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer)
endif()

# Each test_<area>.cpp is one translation unit. They all link into the single
# `kinegrad_tests` binary that CTest runs; `kg_test_<area>` builds one area
# alone (not part of `all`) for quick iteration.
file(GLOB KINEGRAD_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)

function(kinegrad_configure_test target)
  target_link_libraries(${target} PRIVATE kinegrad_test_main kinegrad::kinegrad
                        kinegrad_project_flags Catch2::Catch2)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  if(KINEGRAD_HAVE_URDF)
    target_link_libraries(${target} PRIVATE kinegrad::urdf)
    target_compile_definitions(${target} PRIVATE KINEGRAD_TEST_HAVE_URDF=1)
  endif()
  if(KINEGRAD_HAVE_IO)
    target_link_libraries(${target} PRIVATE kinegrad::io)
    target_compile_definitions(${target} PRIVATE KINEGRAD_TEST_HAVE_IO=1)
  endif()
  target_compile_definitions(${target} PRIVATE
    KINEGRAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    KINEGRAD_BINARY_DIR="${PROJECT_BINARY_DIR}")
  # The CLI tests (test_cli.cpp) run the built `kinegrad`; without the target they are skipped.
  if(TARGET kinegrad_cli)
    target_compile_definitions(${target} PRIVATE KINEGRAD_TEST_CLI="$<TARGET_FILE:kinegrad_cli>")
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/extra_deps.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/extra_deps.cmake)
  endif()
endfunction()

# Under the sanitizers the template-heavy files with little run time are compiled at -O0: less
# compiler CPU and memory, and their cases still run in seconds (the longest, the autoencoder's
# smoke training, in 30 s). At -O1 with ASan, test_kinematics.cpp needed 3.0 GB, test_pipeline.cpp
# (one hidden case, not in CTest) 3.0 GB, test_grasp_change.cpp 1.9 GB, test_usability.cpp 2.6 GB,
# test_schema.cpp 2.9 GB, test_nn*.cpp 1.65 GB, test_perception_training.cpp 1.7 GB (its training
# case takes 265 s under ASan in kinegrad_tests either way), test_perception_cli.cpp 1.7 GB; test_ad.cpp,
# before it was split in six, 511 -> 228 s of compiler CPU. docs/benchmarks.md has the figures per file.
if(KINEGRAD_SANITIZE)
  file(GLOB _kg_ad_sources ${CMAKE_CURRENT_SOURCE_DIR}/test_ad*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_control*.cpp
       ${CMAKE_CURRENT_SOURCE_DIR}/test_dynamics.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_grasp_change.cpp
       ${CMAKE_CURRENT_SOURCE_DIR}/test_kinematics.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_kinematics_dual.cpp
       ${CMAKE_CURRENT_SOURCE_DIR}/test_nn.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_nn_autoencoder.cpp
       ${CMAKE_CURRENT_SOURCE_DIR}/test_perception_cli.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_perception_training.cpp
       ${CMAKE_CURRENT_SOURCE_DIR}/test_pipeline.cpp
       ${CMAKE_CURRENT_SOURCE_DIR}/test_schema*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_usability*.cpp)
  set_source_files_properties(${_kg_ad_sources} PROPERTIES COMPILE_OPTIONS -O0)
endif()
# Helper translation units of one test file: tests/support/<name>.cpp, listed here by the
# area whose test file uses it (the area's kg_test_<area> links it too). A helper holds code
# a test calls but that would make its file too heavy to compile in one piece.
set(KINEGRAD_TEST_HELPERS_pipeline ${CMAKE_CURRENT_SOURCE_DIR}/support/small_detector.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/support/pipeline_fit.cpp)
set(_kg_all_helpers ${KINEGRAD_TEST_HELPERS_pipeline})
if(KINEGRAD_SANITIZE)
  set_source_files_properties(${KINEGRAD_TEST_HELPERS_pipeline} PROPERTIES COMPILE_OPTIONS -O0)
endif()
add_executable(kinegrad_tests ${KINEGRAD_TEST_SOURCES} ${_kg_all_helpers})
kinegrad_configure_test(kinegrad_tests)

foreach(src ${KINEGRAD_TEST_SOURCES})
  get_filename_component(area ${src} NAME_WE)
  string(REPLACE "test_" "" area ${area})
  add_executable(kg_test_${area} EXCLUDE_FROM_ALL ${src} ${KINEGRAD_TEST_HELPERS_${area}})
  kinegrad_configure_test(kg_test_${area})
endforeach()

# A test whose subject is missing fails with this marker (tests/support/skip.hpp);
# CTest reports it as skipped, never as passed. The cases are discovered file by
# file (Catch's `-#` tags every case with [#<file>]) so that the cases of one file
# share a RESOURCE_LOCK: `ctest -j N` runs files side by side, never two cases of
# one file at once (they may share scratch files), and no lock spans two files.
# Hidden cases ([.], e.g. the full-size pipeline check) stay out of CTest. Each CTest entry runs
# its case by name with `-w NoTests`, so a name that no longer matches a case fails instead of
# passing with nothing run; and a case name must not contain ';' (CMake splits the discovered list
# there: such a case was registered as two names that matched nothing, and never ran in CTest).
foreach(src ${KINEGRAD_TEST_SOURCES})
  get_filename_component(_kg_file ${src} NAME_WE)
  catch_discover_tests(kinegrad_tests TEST_SPEC "-#" "[#${_kg_file}]~[.]" EXTRA_ARGS -w NoTests
    PROPERTIES SKIP_REGULAR_EXPRESSION "KINEGRAD_TEST_SKIPPED:" RESOURCE_LOCK "kinegrad_${_kg_file}")
endforeach()

# Area-specific CTest entries (e.g. the install/consumer test) live in tests/*.cmake.
# The header-alone, install, quick-start and scalar-mismatch checks compile,
# install or run an example rather than test a code path of their own, so a
# sanitizer build (CI's second stage, which builds only kinegrad_tests) would
# only repeat them: they are registered in ordinary builds only.
file(GLOB KINEGRAD_TEST_CMAKE CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ctest_*.cmake)
foreach(f ${KINEGRAD_TEST_CMAKE})
  get_filename_component(_kg_ctest_name ${f} NAME_WE)
  if(KINEGRAD_SANITIZE AND _kg_ctest_name MATCHES "^ctest_(headers|install|quickstart|usability)$")
    continue()
  endif()
  include(${f})
endforeach()
