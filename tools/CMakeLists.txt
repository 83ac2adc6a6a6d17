# The `kinegrad` command-line tool (info / fk / jacobian / render / train-keypoints / keypoints / place).
if(NOT TARGET kinegrad::io)
  message(STATUS "kinegrad: nlohmann-json not found, the kinegrad CLI is not built")
  return()
endif()
add_executable(kinegrad_cli kinegrad.cpp cmd_render.cpp cmd_keypoints.cpp cmd_train_keypoints.cpp cmd_place.cpp
  place_plan.cpp train_detector.cpp)
set_target_properties(kinegrad_cli PROPERTIES OUTPUT_NAME kinegrad)
target_link_libraries(kinegrad_cli PRIVATE kinegrad::urdf kinegrad::io kinegrad_project_flags)
target_include_directories(kinegrad_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# Under the sanitizers the subcommand files that instantiate the heavy templates (the detector's
# training; detection with the scene; the planner) are compiled at -O0: at -O1 with ASan + UBSan
# they need 1.86, 1.65 and 1.53 GB of compiler memory. The CLI tests run them for a few steps only.
if(KINEGRAD_SANITIZE)
  set_source_files_properties(cmd_train_keypoints.cpp train_detector.cpp cmd_place.cpp place_plan.cpp
    PROPERTIES COMPILE_OPTIONS -O0)
endif()
