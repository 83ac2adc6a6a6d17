# A downstream project that uses an installed kinegrad through find_package.
# The test suite configures and builds it against a fresh `cmake --install`.
cmake_minimum_required(VERSION 3.16)
project(kinegrad_consumer LANGUAGES CXX)
find_package(kinegrad CONFIG REQUIRED)
add_executable(app main.cpp)
target_link_libraries(app kinegrad::kinegrad)
if(TARGET kinegrad::urdf)
  add_executable(app_urdf main_urdf.cpp)
  target_link_libraries(app_urdf kinegrad::urdf)
endif()
