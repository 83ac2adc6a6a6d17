# Optional test dependencies, included by kinegrad_configure_test(${target}).
#
# Orocos KDL + kdl_parser: an independent reference for FK and Jacobians
# (tests/test_kinematics_kdl.cpp). kdl_parser's CMake package needs ROS's
# ament/catkin, so the library and header are located directly.
find_package(orocos_kdl QUIET)
find_library(KINEGRAD_KDL_PARSER_LIBRARY kdl_parser)
find_path(KINEGRAD_KDL_PARSER_INCLUDE_DIR kdl_parser/kdl_parser.hpp)
if(orocos_kdl_FOUND AND KINEGRAD_KDL_PARSER_LIBRARY AND KINEGRAD_KDL_PARSER_INCLUDE_DIR AND KINEGRAD_HAVE_URDF)
  target_link_libraries(${target} PRIVATE ${KINEGRAD_KDL_PARSER_LIBRARY} ${orocos_kdl_LIBRARIES})
  target_include_directories(${target} PRIVATE ${orocos_kdl_INCLUDE_DIRS} ${KINEGRAD_KDL_PARSER_INCLUDE_DIR})
  target_compile_definitions(${target} PRIVATE KINEGRAD_TEST_HAVE_KDL=1)
endif()
