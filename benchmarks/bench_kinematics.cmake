# Plain -O3 (CMake's Release flags) besides the -O3 -march=native and -O2 copies.
if(KINEGRAD_BENCH_PORTABLE)
  kinegrad_add_benchmark(${name}_O3 ${src} -O3)
endif()
# Orocos KDL (and kdl_parser, which builds the KDL chain from the same URDF) as
# the baseline of bench_kinematics. kdl_parser's CMake package drags in ROS
# (ament/catkin) and fails outside it, so the library is located directly.
find_package(orocos_kdl QUIET)
find_library(KINEGRAD_KDL_PARSER_LIBRARY kdl_parser)
find_path(KINEGRAD_KDL_PARSER_INCLUDE_DIR kdl_parser/kdl_parser.hpp)
if(orocos_kdl_FOUND AND KINEGRAD_KDL_PARSER_LIBRARY AND KINEGRAD_KDL_PARSER_INCLUDE_DIR)
  foreach(_kg_t ${name} ${name}_O2 ${name}_O3)
    if(TARGET ${_kg_t})
      target_link_libraries(${_kg_t} PRIVATE ${KINEGRAD_KDL_PARSER_LIBRARY} ${orocos_kdl_LIBRARIES})
      target_include_directories(${_kg_t} PRIVATE ${orocos_kdl_INCLUDE_DIRS} ${KINEGRAD_KDL_PARSER_INCLUDE_DIR})
      target_compile_definitions(${_kg_t} PRIVATE KINEGRAD_BENCH_HAVE_KDL=1)
    endif()
  endforeach()
else()
  message(STATUS "kinegrad: Orocos KDL / kdl_parser not found, bench_kinematics runs without its baseline")
endif()
