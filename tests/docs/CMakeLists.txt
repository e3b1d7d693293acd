# The docs against the code: every `fbrl` command of docs/results.md and docs/guide/ parses and
# validates (small ones run), every relative link of the Markdown pages resolves, and the two
# things these rely on work (`--dry-run`, and `fbrl plot`'s y-range).
find_program(FBRL_PYTHON3 python3)
if(NOT FBRL_PYTHON3)
  message(STATUS "python3 not found: the docs tests are left out")
  return()
endif()
add_test(NAME docs.commands
  COMMAND ${FBRL_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_docs.py commands $<TARGET_FILE:fbrl>
    ${PROJECT_SOURCE_DIR})
add_test(NAME docs.links
  COMMAND ${FBRL_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_docs.py links ${PROJECT_SOURCE_DIR})
add_test(NAME docs.cli
  COMMAND ${FBRL_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_docs.py cli $<TARGET_FILE:fbrl>)
set_tests_properties(docs.commands docs.links docs.cli PROPERTIES LABELS docs TIMEOUT 600)
