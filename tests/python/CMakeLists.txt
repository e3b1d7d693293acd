# The pytest suite of the Python package, as one CTest test: the build tree's package
# (PYTHONPATH) against the fbrl binary of the same build.
add_test(NAME python.pytest
  COMMAND ${FBRL_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(python.pytest PROPERTIES
  LABELS python
  TIMEOUT 600
  ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;FBRL_EXE=$<TARGET_FILE:fbrl>;PYTHONDONTWRITEBYTECODE=1")
