# The `kinegrad` command-line tool (info / fk / jacobian / render / train-keypoints / keypoints / place).
if(NOT TARGET kinegrad::io)
  message(STATUS "kinegrad: nlohmann-json not found, the kinegrad CLI is not built")
  return()
endif()
add_executable(kinegrad_cli kinegrad.cpp cmd_render.cpp cmd_keypoints.cpp cmd_place.cpp)
set_target_properties(kinegrad_cli PROPERTIES OUTPUT_NAME kinegrad)
target_link_libraries(kinegrad_cli PRIVATE kinegrad::urdf kinegrad::io kinegrad_project_flags)
target_include_directories(kinegrad_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
