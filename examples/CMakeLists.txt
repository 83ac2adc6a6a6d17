# One executable per examples/*.cpp (the consumer/ folder is a separate project, built by the
# install test). A program split into stages has a folder of the same name (examples/NAME/*.cpp,
# one translation unit per stage: issue 14, no TU above 1.5 GB of compiler memory in any build);
# support/ is a small library of out-of-line helpers the experiment programs share.
file(GLOB KINEGRAD_EXAMPLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB KINEGRAD_EXAMPLE_SUPPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
add_library(kinegrad_example_support STATIC ${KINEGRAD_EXAMPLE_SUPPORT_SOURCES})
kinegrad_link_available(kinegrad_example_support)
target_include_directories(kinegrad_example_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
set(KINEGRAD_EXAMPLE_PART_SOURCES ${KINEGRAD_EXAMPLE_SUPPORT_SOURCES})
foreach(src ${KINEGRAD_EXAMPLE_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  file(GLOB stages CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cpp)
  add_executable(${name} ${src} ${stages})
  list(APPEND KINEGRAD_EXAMPLE_PART_SOURCES ${stages})
  kinegrad_link_available(${name})
  target_link_libraries(${name} PRIVATE kinegrad_example_support)
  target_compile_definitions(${name} PRIVATE KINEGRAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
# Under the sanitizers the example TUs are compiled at -O0, as the CLI's heavy files are
# (tools/CMakeLists.txt), and GCC collects its garbage more often (ggc-min-expand 10 %,
# ggc-min-heapsize 32 MB instead of 30 % and the RAM-based default): at CI's -O1 with ASan +
# UBSan the single-file programs need up to 2.8 GB of compiler memory (quickstart.cpp), at -O0
# up to 2.3 GB, and at -O0 with these parameters at most 1.35 GB, for about 1.3x the compile
# time (docs/benchmarks.md, "Sixth pass"). A user's own program under the sanitizers can take
# the same flags.
if(KINEGRAD_SANITIZE)
  set(_kg_example_low_memory -O0)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    list(APPEND _kg_example_low_memory --param=ggc-min-expand=10 --param=ggc-min-heapsize=32768)
  endif()
  set_source_files_properties(${KINEGRAD_EXAMPLE_SOURCES} ${KINEGRAD_EXAMPLE_PART_SOURCES}
    PROPERTIES COMPILE_OPTIONS "${_kg_example_low_memory}")
endif()
