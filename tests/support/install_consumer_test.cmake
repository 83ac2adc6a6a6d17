# cmake -P script: configure kinegrad with no tests/examples, install it, then
# configure, build and run the consumer project against the installed copy:
#  1. find_package(kinegrad COMPONENTS urdf io) (when both were installed): both programs;
#  2. a core-only consumer with urdfdom and nlohmann-json hidden
#     (CMAKE_DISABLE_FIND_PACKAGE_*): only Eigen is visible, find_package(kinegrad)
#     must still succeed and the core program build and run;
#  3. with urdfdom hidden, find_package(kinegrad COMPONENTS urdf) must fail, saying why.
file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "command failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(run_output "${out}${err}" PARENT_SCOPE)
endfunction()

run(${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${WORK_DIR}/kinegrad -G ${GENERATOR}
    -DCMAKE_INSTALL_PREFIX=${prefix} -DKINEGRAD_BUILD_TESTS=OFF -DKINEGRAD_BUILD_EXAMPLES=OFF
    -DKINEGRAD_BUILD_TOOLS=OFF -DKINEGRAD_BUILD_BENCHMARKS=OFF)
run(${CMAKE_COMMAND} --install ${WORK_DIR}/kinegrad)
set(cmake_dir ${prefix}/share/kinegrad/cmake)
if(NOT EXISTS ${cmake_dir}/kinegradConfigVersion.cmake)
  message(FATAL_ERROR "kinegradConfigVersion.cmake was not installed")
endif()
# The core's targets file must not name any optional dependency.
file(GLOB core_targets ${cmake_dir}/kinegradTargets*.cmake)
foreach(f IN LISTS core_targets)
  file(READ ${f} text)
  if(text MATCHES "urdfdom|nlohmann|console_bridge|tinyxml")
    message(FATAL_ERROR "${f} (the core's targets) names an optional dependency")
  endif()
endforeach()
set(have_urdf OFF)
set(have_io OFF)
set(components "")
if(EXISTS ${cmake_dir}/kinegradUrdfTargets.cmake)
  set(have_urdf ON)
  list(APPEND components urdf)
endif()
if(EXISTS ${cmake_dir}/kinegradIoTargets.cmake)
  set(have_io ON)
  list(APPEND components io)
endif()
string(REPLACE ";" "\\;" components_arg "${components}")

# 1. The components asked for by name.
run(${CMAKE_COMMAND} -S ${SOURCE_DIR}/examples/consumer -B ${WORK_DIR}/consumer -G ${GENERATOR}
    -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release "-DKINEGRAD_CONSUMER_COMPONENTS=${components_arg}")
if(have_urdf AND NOT run_output MATCHES "kinegrad::urdf available")
  message(FATAL_ERROR "COMPONENTS ${components}: kinegrad::urdf was not defined\n${run_output}")
endif()
if(have_io AND NOT run_output MATCHES "kinegrad::io available")
  message(FATAL_ERROR "COMPONENTS ${components}: kinegrad::io was not defined\n${run_output}")
endif()
run(${CMAKE_COMMAND} --build ${WORK_DIR}/consumer)
run(${WORK_DIR}/consumer/app)
if(have_urdf)
  run(${WORK_DIR}/consumer/app_urdf)
endif()

# 2. Core only, with only Eigen visible.
set(hide -DCMAKE_DISABLE_FIND_PACKAGE_urdfdom=ON -DCMAKE_DISABLE_FIND_PACKAGE_nlohmann_json=ON
    -DCMAKE_DISABLE_FIND_PACKAGE_console_bridge=ON -DCMAKE_DISABLE_FIND_PACKAGE_TinyXML=ON)
run(${CMAKE_COMMAND} -S ${SOURCE_DIR}/examples/consumer -B ${WORK_DIR}/consumer_core -G ${GENERATOR}
    -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release -DKINEGRAD_CONSUMER_CORE_ONLY=ON ${hide})
if(run_output MATCHES "kinegrad::urdf available|kinegrad::io available")
  message(FATAL_ERROR "core-only consumer: an optional target was defined with its dependency hidden\n${run_output}")
endif()
run(${CMAKE_COMMAND} --build ${WORK_DIR}/consumer_core --target app)
run(${WORK_DIR}/consumer_core/app)

# 3. Asking for a component whose dependency is missing fails and says why.
if(have_urdf)
  execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR}/examples/consumer -B ${WORK_DIR}/consumer_missing
                          -G ${GENERATOR} -DCMAKE_PREFIX_PATH=${prefix} -DKINEGRAD_CONSUMER_COMPONENTS=urdf ${hide}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(rc EQUAL 0 OR NOT "${out}${err}" MATCHES "needs urdfdom")
    message(FATAL_ERROR "COMPONENTS urdf with urdfdom hidden: expected a failure naming urdfdom (rc ${rc})\n${out}\n${err}")
  endif()
endif()
message(STATUS "consumer project built and ran against ${prefix} (components: ${components}; core only: ok)")
