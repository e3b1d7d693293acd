# The `docs` target: the Doxygen API reference of bn, inference, planning and domains, from their
# public headers, with undocumented public entities treated as errors (docs/Doxyfile.in).
include_guard(GLOBAL)

function(fbrl_add_docs_target)
  find_program(FBRL_DOXYGEN doxygen)
  if(NOT FBRL_DOXYGEN)
    add_custom_target(docs
      COMMAND ${CMAKE_COMMAND} -E echo
        "fbrl: the docs target needs doxygen (the Debian package doxygen); reconfigure after installing it"
      COMMAND ${CMAKE_COMMAND} -E false)
    return()
  endif()
  set(roots "")
  foreach(module bn inference planning domains)
    list(APPEND roots "${PROJECT_SOURCE_DIR}/${module}/include")
  endforeach()
  list(JOIN roots " " FBRL_DOCS_INPUT)
  set(FBRL_DOCS_INCLUDE_ROOTS "${FBRL_DOCS_INPUT}")
  set(FBRL_DOCS_OUTPUT "${PROJECT_BINARY_DIR}/docs")
  configure_file(${PROJECT_SOURCE_DIR}/docs/Doxyfile.in ${PROJECT_BINARY_DIR}/docs/Doxyfile @ONLY)
  file(GLOB_RECURSE headers CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bn/include/*.hpp
    ${PROJECT_SOURCE_DIR}/inference/include/*.hpp ${PROJECT_SOURCE_DIR}/planning/include/*.hpp
    ${PROJECT_SOURCE_DIR}/domains/include/*.hpp)
  # A stamp, written only when doxygen succeeded: a run that failed on a warning leaves HTML
  # behind, and must not count as up to date.
  set(stamp ${PROJECT_BINARY_DIR}/docs/doxygen.stamp)
  add_custom_command(OUTPUT ${stamp}
    COMMAND ${CMAKE_COMMAND} -E rm -f ${stamp}
    COMMAND ${FBRL_DOXYGEN} ${PROJECT_BINARY_DIR}/docs/Doxyfile
    COMMAND ${CMAKE_COMMAND} -E touch ${stamp}
    DEPENDS ${headers} ${PROJECT_BINARY_DIR}/docs/Doxyfile
    WORKING_DIRECTORY ${PROJECT_BINARY_DIR}/docs
    COMMENT "API reference (Doxygen): ${PROJECT_BINARY_DIR}/docs/html/index.html"
    VERBATIM)
  add_custom_target(docs DEPENDS ${stamp})
endfunction()
