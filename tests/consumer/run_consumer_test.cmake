# Installs the fbrl build tree into a temporary prefix, then configures and builds the outside
# consumer project against it with find_package(fbrl CONFIG).
file(REMOVE_RECURSE "${FBRL_WORK_DIR}")
set(prefix "${FBRL_WORK_DIR}/prefix")
execute_process(COMMAND "${CMAKE_COMMAND}" --install "${FBRL_BUILD_DIR}" --prefix "${prefix}"
  RESULT_VARIABLE rc OUTPUT_QUIET)
if(rc)
  message(FATAL_ERROR "installing fbrl into ${prefix} failed: ${rc}")
endif()
execute_process(COMMAND "${CMAKE_COMMAND}" -S "${FBRL_CONSUMER_SOURCE}" -B "${FBRL_WORK_DIR}/build"
  -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER} -DCMAKE_BUILD_TYPE=Release
  RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "configuring the consumer project failed: ${rc}")
endif()
execute_process(COMMAND "${CMAKE_COMMAND}" --build "${FBRL_WORK_DIR}/build" RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "building the consumer project failed: ${rc}")
endif()
foreach(exe consumer_bn consumer_planning)
  execute_process(COMMAND "${FBRL_WORK_DIR}/build/${exe}" RESULT_VARIABLE rc)
  if(rc)
    message(FATAL_ERROR "${exe} exited with ${rc}")
  endif()
endforeach()
