# The Python package `fbrl`: the compiled extension fbrl._fbrl (pybind11) plus the thin
# pure-Python modules of python/fbrl/. In the build tree the package is assembled in
# ${CMAKE_CURRENT_BINARY_DIR} (build/release/python), so PYTHONPATH=build/release/python works;
# `cmake --install` copies it to FBRL_PYTHON_INSTALL_DIR under the install prefix.
#
# Python is looked up with the NumPy component: an interpreter without numpy (e.g. one that
# shadows the system's on PATH) is skipped in favour of the system interpreter when that one has
# it. Pass -DPython3_EXECUTABLE=... to choose.
find_package(Python3 3.9 COMPONENTS Interpreter Development.Module NumPy QUIET)
if(NOT Python3_NumPy_FOUND AND NOT DEFINED CACHE{Python3_EXECUTABLE} AND EXISTS /usr/bin/python3)
  get_cmake_property(_cache_vars CACHE_VARIABLES)
  foreach(_v IN LISTS _cache_vars)
    if(_v MATCHES "^_Python3_")
      unset(${_v} CACHE)
    endif()
  endforeach()
  unset(Python3_EXECUTABLE)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The interpreter of the fbrl package")
  find_package(Python3 3.9 COMPONENTS Interpreter Development.Module NumPy QUIET)
endif()
if(NOT Python3_FOUND OR NOT Python3_NumPy_FOUND)
  message(STATUS "fbrl Python package: skipped (Python 3 with its headers and numpy not found)")
  return()
endif()
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "fbrl Python package: skipped (pybind11 not found)")
  return()
endif()
set(FBRL_PYTHON_ENABLED ON PARENT_SCOPE)
set(FBRL_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} CACHE INTERNAL "The interpreter of the package")

# The extension is a shared object, so the static libraries it links must be position
# independent. The fbrl modules are already (fbrl_add_module); the experiment runner is the one
# library that is not, and only needs it when the package is built.
set_target_properties(fbrl_experiment PROPERTIES POSITION_INDEPENDENT_CODE ON)

set(_package_dir ${CMAKE_CURRENT_BINARY_DIR}/fbrl)
pybind11_add_module(fbrl_python MODULE
  src/module.cpp
  src/errors.cpp
  src/bn.cpp
  src/network.cpp
  src/domains.cpp
  src/agents.cpp
  src/python_model.cpp
  src/experiments.cpp)
target_link_libraries(fbrl_python PRIVATE fbrl_experiment Python3::NumPy)
set_target_properties(fbrl_python PROPERTIES
  OUTPUT_NAME _fbrl
  LIBRARY_OUTPUT_DIRECTORY ${_package_dir})
target_compile_definitions(fbrl_python PRIVATE FBRL_VERSION_STRING="${PROJECT_VERSION}")
fbrl_target_defaults(fbrl_python)
fbrl_precompile_headers(fbrl_python <pybind11/pybind11.h> <pybind11/stl.h> <pybind11/numpy.h>)

# The pure-Python parts, copied next to the extension at every build (cheap; keeps the build
# tree's package complete without a configure step after an edit).
file(GLOB _py_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fbrl/*.py
  ${CMAKE_CURRENT_SOURCE_DIR}/fbrl/*.pyi ${CMAKE_CURRENT_SOURCE_DIR}/fbrl/py.typed)
set(_py_outputs)
foreach(_src IN LISTS _py_sources)
  get_filename_component(_name ${_src} NAME)
  add_custom_command(OUTPUT ${_package_dir}/${_name}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${_src} ${_package_dir}/${_name}
    DEPENDS ${_src} VERBATIM)
  list(APPEND _py_outputs ${_package_dir}/${_name})
endforeach()
add_custom_target(fbrl_python_sources ALL DEPENDS ${_py_outputs})
add_dependencies(fbrl_python fbrl_python_sources)

# Install into the interpreter's site directory, relative to the install prefix:
# lib/pythonX.Y/<site-packages or dist-packages, as the interpreter names it>.
get_filename_component(_site_name "${Python3_SITEARCH}" NAME)
# Always lib/, never a multiarch libdir: that is where Python looks.
set(FBRL_PYTHON_INSTALL_DIR
  "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/${_site_name}"
  CACHE STRING "Where `cmake --install` puts the fbrl package (relative: under the prefix)")
install(TARGETS fbrl_python LIBRARY DESTINATION ${FBRL_PYTHON_INSTALL_DIR}/fbrl)
install(FILES ${_py_sources} DESTINATION ${FBRL_PYTHON_INSTALL_DIR}/fbrl)
