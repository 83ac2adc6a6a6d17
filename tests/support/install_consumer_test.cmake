# cmake -P script: configure kinegrad with no tests/examples, install it, then
# configure, build and run the consumer project against the installed copy.
file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "command failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
endfunction()

run(${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${WORK_DIR}/kinegrad -G ${GENERATOR}
    -DCMAKE_INSTALL_PREFIX=${prefix} -DKINEGRAD_BUILD_TESTS=OFF -DKINEGRAD_BUILD_EXAMPLES=OFF
    -DKINEGRAD_BUILD_TOOLS=OFF -DKINEGRAD_BUILD_BENCHMARKS=OFF)
run(${CMAKE_COMMAND} --install ${WORK_DIR}/kinegrad)
if(NOT EXISTS ${prefix}/share/kinegrad/cmake/kinegradConfigVersion.cmake)
  message(FATAL_ERROR "kinegradConfigVersion.cmake was not installed")
endif()
run(${CMAKE_COMMAND} -S ${SOURCE_DIR}/examples/consumer -B ${WORK_DIR}/consumer -G ${GENERATOR}
    -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release)
run(${CMAKE_COMMAND} --build ${WORK_DIR}/consumer)
run(${WORK_DIR}/consumer/app)
if(EXISTS ${WORK_DIR}/consumer/app_urdf)
  run(${WORK_DIR}/consumer/app_urdf)
endif()
message(STATUS "consumer project built and ran against ${prefix}")
