# Fails when a kinegrad header includes one from a higher layer.
#   cmake -DKINEGRAD_INCLUDE_DIR=<repo>/include -P cmake/check_layers.cmake
#
# The layer table (docs/design.md draws it). A header may include headers of its
# own folder and of strictly lower layers, never of its own layer's other folders
# or of a higher one (layer 0 is one unit). Every folder under include/kinegrad/ must be in the table,
# so a new folder is placed on purpose.
#   0  port.hpp errors.hpp random.hpp scalar.hpp fwd.hpp version.hpp detail/
#   1  ad/
#   2  spatial/
#   3  kinematics/
#   4  camera/  robots/         (robots: built-in robots in code, Eigen only)
#   5  optim/
#   6  schema/
#   7  control/
#   8  data/                    (plain image and data-set types)
#   9  nn/
#   10 scene/  perception/  dynamics/
#   11 io/                      (the edge: files, URDF; nothing below includes io)
#   12 kinegrad.hpp             (the umbrella: the core only, never io/)

if(NOT KINEGRAD_INCLUDE_DIR)
  message(FATAL_ERROR "check_layers: pass -DKINEGRAD_INCLUDE_DIR=<repo>/include")
endif()

set(_layer_port.hpp 0)
set(_layer_errors.hpp 0)
set(_layer_random.hpp 0)
set(_layer_scalar.hpp 0)
set(_layer_fwd.hpp 0)
set(_layer_version.hpp 0)
set(_layer_detail 0)
set(_layer_ad 1)
set(_layer_spatial 2)
set(_layer_kinematics 3)
set(_layer_camera 4)
set(_layer_robots 4)
set(_layer_optim 5)
set(_layer_schema 6)
set(_layer_control 7)
set(_layer_data 8)
set(_layer_nn 9)
set(_layer_scene 10)
set(_layer_perception 10)
set(_layer_dynamics 10)
set(_layer_io 11)
set(_layer_kinegrad.hpp 12)

# The layer unit of a path relative to include/kinegrad: its folder, or the file
# name for a top-level header.
function(_kg_unit rel out)
  string(FIND "${rel}" "/" slash)
  if(slash EQUAL -1)
    set(${out} "${rel}" PARENT_SCOPE)
  else()
    string(SUBSTRING "${rel}" 0 ${slash} unit)
    set(${out} "${unit}" PARENT_SCOPE)
  endif()
endfunction()

set(_root "${KINEGRAD_INCLUDE_DIR}/kinegrad")
file(GLOB_RECURSE _headers RELATIVE "${_root}" "${_root}/*.hpp")
list(SORT _headers)
set(_errors "")
set(_count 0)
foreach(rel IN LISTS _headers)
  _kg_unit("${rel}" unit)
  if(NOT DEFINED _layer_${unit})
    list(APPEND _errors "${rel}: '${unit}' is not in the layer table (cmake/check_layers.cmake, docs/design.md)")
    continue()
  endif()
  set(from ${_layer_${unit}})
  file(STRINGS "${_root}/${rel}" lines REGEX "^[ \t]*#[ \t]*include[ \t]*[\"<]kinegrad/")
  foreach(line IN LISTS lines)
    string(REGEX REPLACE "^[ \t]*#[ \t]*include[ \t]*[\"<]kinegrad/([^\">]+)[\">].*$" "\\1" target "${line}")
    math(EXPR _count "${_count} + 1")
    _kg_unit("${target}" tunit)
    if(NOT DEFINED _layer_${tunit})
      list(APPEND _errors "${rel}: includes kinegrad/${target}, whose '${tunit}' is not in the layer table")
      continue()
    endif()
    set(to ${_layer_${tunit}})
    if(tunit STREQUAL unit OR (from EQUAL 0 AND to EQUAL 0))
      continue()  # own folder; layer 0 is one unit (its headers may use each other)
    endif()
    if(NOT to LESS from)
      list(APPEND _errors
           "${rel} (layer ${from}, ${unit}) includes kinegrad/${target} (layer ${to}, ${tunit}): headers may include only lower layers")
    endif()
  endforeach()
endforeach()

list(LENGTH _headers _nheaders)
if(_errors)
  list(JOIN _errors "\n  " _msg)
  message(FATAL_ERROR "layer check failed:\n  ${_msg}")
endif()
message(STATUS "layer check: ${_nheaders} headers, ${_count} kinegrad includes, all point down")
