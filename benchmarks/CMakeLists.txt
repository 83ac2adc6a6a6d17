find_package(benchmark REQUIRED)
# One executable per benchmarks/bench_<area>.cpp, built with -O3 -march=native.
# KINEGRAD_BENCH_PORTABLE=ON also builds a plain -O2 copy (<name>_O2) of each,
# to check that speed does not hinge on AVX. Optional extra dependencies of a
# benchmark go in benchmarks/<name>.cmake (included with ${name} set).
file(GLOB KINEGRAD_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
option(KINEGRAD_BENCH_PORTABLE "Also build -O2 (no -march=native) copies of the benchmarks" ON)

function(kinegrad_add_benchmark target src)
  add_executable(${target} ${src})
  kinegrad_link_available(${target})
  target_link_libraries(${target} PRIVATE benchmark::benchmark)
  target_compile_options(${target} PRIVATE ${ARGN})
  string(REPLACE ";" " " _kg_flags "${ARGN}")
  target_compile_definitions(${target} PRIVATE KINEGRAD_BENCH_FLAGS="${_kg_flags}")
  target_compile_definitions(${target} PRIVATE KINEGRAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endfunction()

foreach(src ${KINEGRAD_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  kinegrad_add_benchmark(${name} ${src} -O3 -march=native)
  if(KINEGRAD_BENCH_PORTABLE)
    kinegrad_add_benchmark(${name}_O2 ${src} -O2)
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${name}.cmake)
  endif()
endforeach()
