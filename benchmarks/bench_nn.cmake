# GCC 12 reports -Wmaybe-uninitialized inside Eigen 3.4's AVX-512 packet code
# (a known false positive, triggered by -march=native); it is not in kinegrad's code.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(${name} PRIVATE -Wno-maybe-uninitialized)
  if(TARGET ${name}_O2)
    target_compile_options(${name}_O2 PRIVATE -Wno-maybe-uninitialized)
  endif()
endif()
