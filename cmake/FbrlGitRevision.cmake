# Writes OUTPUT, a header defining FBRL_GIT_REVISION as `git describe --always --dirty` of
# SOURCE_DIR ("unknown" outside a git checkout). Run at every build by the fbrl_git_revision
# target; the file is rewritten only when the revision changed, so nothing recompiles otherwise.
set(_revision "unknown")
if(GIT_EXECUTABLE)
  execute_process(COMMAND ${GIT_EXECUTABLE} --no-optional-locks describe --always --dirty
    WORKING_DIRECTORY ${SOURCE_DIR}
    OUTPUT_VARIABLE _described OUTPUT_STRIP_TRAILING_WHITESPACE
    ERROR_QUIET RESULT_VARIABLE _result)
  if(_result EQUAL 0 AND NOT _described STREQUAL "")
    set(_revision "${_described}")
  endif()
endif()
set(_content "// Generated at build time by cmake/FbrlGitRevision.cmake.\n#pragma once\n#define FBRL_GIT_REVISION \"${_revision}\"\n")
if(EXISTS "${OUTPUT}")
  file(READ "${OUTPUT}" _old)
else()
  set(_old "")
endif()
if(NOT _old STREQUAL _content)
  file(WRITE "${OUTPUT}" "${_content}")
endif()
