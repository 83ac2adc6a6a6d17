# GCC 12 reports -Wmaybe-uninitialized inside Eigen 3.4's AVX-512 packet code
# (a known false positive, triggered by -march=native); it is not in kinegrad's code.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(${name} PRIVATE -Wno-maybe-uninitialized)
  if(TARGET ${name}_O2)
    target_compile_options(${name}_O2 PRIVATE -Wno-maybe-uninitialized)
  endif()
endif()

# CMake's plain Release flags (-O3, no -march), where most users build; bench_nn_O2 is the -O2 copy.
kinegrad_add_benchmark(bench_nn_O3 ${CMAKE_CURRENT_SOURCE_DIR}/bench_nn.cpp -O3)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(bench_nn_O3 PRIVATE -Wno-maybe-uninitialized)
endif()

# The optional BLAS backend, measured beside the default build: bench_nn_blas is bench_nn with
# EIGEN_USE_BLAS (the float products stay Eigen's, which hands the large ones to sgemm, instead of
# going to the packed kernel; nn/gemm.hpp) against OpenBLAS, built when Debian's
# libopenblas-dev is installed. Run it with OPENBLAS_NUM_THREADS=1: the nn layers make their own
# threads. Benchmarks only: the library itself stays Eigen-only (docs/benchmarks.md).
set(BLA_VENDOR OpenBLAS)
find_package(BLAS QUIET)
if(BLAS_FOUND)
  kinegrad_add_benchmark(bench_nn_blas ${CMAKE_CURRENT_SOURCE_DIR}/bench_nn.cpp -O3 -march=native)
  target_compile_definitions(bench_nn_blas PRIVATE EIGEN_USE_BLAS)
  target_link_libraries(bench_nn_blas PRIVATE ${BLAS_LIBRARIES})
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(bench_nn_blas PRIVATE -Wno-maybe-uninitialized)
  endif()
endif()
