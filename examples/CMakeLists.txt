# One executable per examples/*.cpp (the consumer/ folder is a separate
# project, built by the install test).
file(GLOB KINEGRAD_EXAMPLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${KINEGRAD_EXAMPLE_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  kinegrad_link_available(${name})
  target_compile_definitions(${name} PRIVATE KINEGRAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
