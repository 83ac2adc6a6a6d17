cmake_minimum_required(VERSION 3.16)
project(kinegrad VERSION 0.1.0 LANGUAGES CXX)

# Header-only library. Only the top-level project builds tests, benchmarks,
# examples and the CLI by default; a consumer who adds us as a subdirectory
# gets the targets and nothing else.
string(COMPARE EQUAL "${CMAKE_SOURCE_DIR}" "${PROJECT_SOURCE_DIR}" KINEGRAD_TOP_LEVEL)

option(KINEGRAD_BUILD_TESTS "Build the test suite (needs Catch2 v2)" ${KINEGRAD_TOP_LEVEL})
option(KINEGRAD_BUILD_BENCHMARKS "Build benchmarks (needs Google Benchmark)" OFF)
option(KINEGRAD_BUILD_EXAMPLES "Build the example programs" ${KINEGRAD_TOP_LEVEL})
option(KINEGRAD_BUILD_TOOLS "Build the kinegrad command-line tool" ${KINEGRAD_TOP_LEVEL})
option(KINEGRAD_WERROR "Treat warnings in kinegrad's own code as errors" OFF)
option(KINEGRAD_SANITIZE "Build tests with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(KINEGRAD_OPENMP "Use OpenMP (libgomp) for the nn module's parallel loops" ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# --- kinegrad::kinegrad: the core, Eigen only --------------------------------
add_library(kinegrad INTERFACE)
add_library(kinegrad::kinegrad ALIAS kinegrad)
target_include_directories(kinegrad INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(kinegrad INTERFACE cxx_std_17)
# nn/parallel.hpp runs its threads on std::thread when OpenMP is off.
find_package(Threads REQUIRED)
target_link_libraries(kinegrad INTERFACE Eigen3::Eigen Threads::Threads)

# --- kinegrad::urdf: the URDF loader, adds urdfdom ---------------------------
find_package(urdfdom QUIET)
if(urdfdom_FOUND)
  add_library(kinegrad_urdf INTERFACE)
  add_library(kinegrad::urdf ALIAS kinegrad_urdf)
  set_target_properties(kinegrad_urdf PROPERTIES EXPORT_NAME urdf)
  target_link_libraries(kinegrad_urdf INTERFACE kinegrad urdfdom::urdfdom_model)
  set(KINEGRAD_HAVE_URDF ON)
else()
  message(STATUS "kinegrad: urdfdom not found, kinegrad::urdf is not available")
  set(KINEGRAD_HAVE_URDF OFF)
endif()

# --- kinegrad::io: image, dataset and JSON files (stb + nlohmann-json) -------
find_package(nlohmann_json 3 QUIET)
find_path(KINEGRAD_STB_INCLUDE_DIR stb/stb_image_write.h PATHS /usr/include)
if(nlohmann_json_FOUND AND KINEGRAD_STB_INCLUDE_DIR)
  add_library(kinegrad_io INTERFACE)
  add_library(kinegrad::io ALIAS kinegrad_io)
  set_target_properties(kinegrad_io PROPERTIES EXPORT_NAME io)
  target_include_directories(kinegrad_io INTERFACE $<BUILD_INTERFACE:${KINEGRAD_STB_INCLUDE_DIR}>)
  target_link_libraries(kinegrad_io INTERFACE kinegrad nlohmann_json::nlohmann_json)
  set(KINEGRAD_HAVE_IO ON)
else()
  message(STATUS "kinegrad: nlohmann-json or stb not found, kinegrad::io is not available")
  set(KINEGRAD_HAVE_IO OFF)
endif()

# Flags for kinegrad's own translation units (tests, tools, examples, benchmarks).
add_library(kinegrad_project_flags INTERFACE)
target_compile_options(kinegrad_project_flags INTERFACE -Wall -Wextra -Wpedantic
  $<$<BOOL:${KINEGRAD_WERROR}>:-Werror>)
if(KINEGRAD_OPENMP)
  find_package(OpenMP COMPONENTS CXX)
  if(OpenMP_CXX_FOUND)
    target_link_libraries(kinegrad_project_flags INTERFACE OpenMP::OpenMP_CXX)
  endif()
endif()
if(KINEGRAD_SANITIZE)
  # GCC 12's -Wmaybe-uninitialized gives false positives under ASan (in std::regex
  # and Eigen), so that warning alone is not made an error in sanitizer builds.
  target_compile_options(kinegrad_project_flags INTERFACE
    -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer
    -Wno-maybe-uninitialized)
  target_link_options(kinegrad_project_flags INTERFACE -fsanitize=address,undefined)
endif()

# Links `target` (one of our executables) to the core, our flags and the optional
# kinegrad::urdf / kinegrad::io targets when their dependencies were found.
function(kinegrad_link_available target)
  target_link_libraries(${target} PRIVATE kinegrad::kinegrad kinegrad_project_flags)
  if(KINEGRAD_HAVE_URDF)
    target_link_libraries(${target} PRIVATE kinegrad::urdf)
  endif()
  if(KINEGRAD_HAVE_IO)
    target_link_libraries(${target} PRIVATE kinegrad::io)
  endif()
endfunction()

if(KINEGRAD_BUILD_TOOLS AND KINEGRAD_HAVE_URDF AND EXISTS ${PROJECT_SOURCE_DIR}/tools/CMakeLists.txt)
  add_subdirectory(tools)
endif()

if(KINEGRAD_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

if(KINEGRAD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(KINEGRAD_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()

# --- install (only as the top-level project) ---------------------------------
if(KINEGRAD_TOP_LEVEL)
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  install(DIRECTORY include/kinegrad DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  # One export set per component, so the core's targets file names no urdfdom or
  # nlohmann-json target (cmake/kinegradConfig.cmake.in loads the others on request).
  install(TARGETS kinegrad EXPORT kinegradTargets)
  install(EXPORT kinegradTargets NAMESPACE kinegrad::
          DESTINATION ${CMAKE_INSTALL_DATADIR}/kinegrad/cmake)
  if(KINEGRAD_HAVE_URDF)
    install(TARGETS kinegrad_urdf EXPORT kinegradUrdfTargets)
    install(EXPORT kinegradUrdfTargets NAMESPACE kinegrad::
            DESTINATION ${CMAKE_INSTALL_DATADIR}/kinegrad/cmake)
  endif()
  if(KINEGRAD_HAVE_IO)
    install(TARGETS kinegrad_io EXPORT kinegradIoTargets)
    install(EXPORT kinegradIoTargets NAMESPACE kinegrad::
            DESTINATION ${CMAKE_INSTALL_DATADIR}/kinegrad/cmake)
  endif()
  set(KINEGRAD_INSTALL_HAVE_URDF ${KINEGRAD_HAVE_URDF})
  set(KINEGRAD_INSTALL_HAVE_IO ${KINEGRAD_HAVE_IO})
  configure_package_config_file(cmake/kinegradConfig.cmake.in
    ${PROJECT_BINARY_DIR}/kinegradConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_DATADIR}/kinegrad/cmake)
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/kinegradConfigVersion.cmake
    COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
  install(FILES ${PROJECT_BINARY_DIR}/kinegradConfig.cmake
                ${PROJECT_BINARY_DIR}/kinegradConfigVersion.cmake
          DESTINATION ${CMAKE_INSTALL_DATADIR}/kinegrad/cmake)
  if(KINEGRAD_BUILD_TOOLS AND TARGET kinegrad_cli)
    install(TARGETS kinegrad_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endif()
