# bench_ad measures the dual number where users build (issue 12): besides the -O3
# -march=native and -O2 copies of every benchmark, plain -O3 (CMake's Release flags) and
# -O3 -mavx2 -mfma (a common distribution baseline). scripts/bench_ad_corpus.sh runs all four.
if(KINEGRAD_BENCH_PORTABLE)
  kinegrad_add_benchmark(${name}_O3 ${src} -O3)
  kinegrad_add_benchmark(${name}_avx2 ${src} -O3 -mavx2 -mfma)
endif()
# Optional ceres::Jet comparison for every bench_ad copy: header-only use
# of ceres/jet.h, so only the include directories of Ceres::ceres are needed.
find_package(Ceres QUIET)
if(TARGET Ceres::ceres)
  get_target_property(_kg_ceres_inc Ceres::ceres INTERFACE_INCLUDE_DIRECTORIES)
  foreach(_kg_t ${name} ${name}_O2 ${name}_O3 ${name}_avx2)
    if(TARGET ${_kg_t})
      if(_kg_ceres_inc)
        target_include_directories(${_kg_t} SYSTEM PRIVATE ${_kg_ceres_inc})
      endif()
      target_compile_definitions(${_kg_t} PRIVATE KINEGRAD_BENCH_HAVE_CERES=1)
    endif()
  endforeach()
else()
  message(STATUS "bench_ad: Ceres not found, ceres::Jet is left out of the comparison")
endif()
