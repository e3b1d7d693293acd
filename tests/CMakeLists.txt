include(GoogleTest)

# Shared main for every test executable: prints the seed of a failing randomized test.
add_library(fbrl_test_main STATIC common/test_main.cpp)
target_include_directories(fbrl_test_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(fbrl_test_main PUBLIC GTest::gtest)
fbrl_target_defaults(fbrl_test_main)

add_subdirectory(bn)
add_subdirectory(inference)
add_subdirectory(domains)
add_subdirectory(planning)
if(FBRL_BUILD_APPS)
  add_subdirectory(apps)
  add_subdirectory(docs)
  # Real Slurm; not under sanitizers (the jobs would be slow, the code is tested above).
  if(NOT FBRL_SANITIZE)
    add_subdirectory(slurm)
  endif()
endif()
if(FBRL_PYTHON_ENABLED)
  add_subdirectory(python)
endif()

# The outside consumer project, built against an installed copy of fbrl in a temporary prefix.
# Skipped under sanitizers: the installed libraries would need the consumer to link the runtimes.
if(NOT FBRL_SANITIZE)
  add_test(NAME consumer.find_package
    COMMAND ${CMAKE_COMMAND}
      -DFBRL_BUILD_DIR=${PROJECT_BINARY_DIR}
      -DFBRL_CONSUMER_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer
      -DFBRL_WORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer-work
      -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER}
      -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)
  set_tests_properties(consumer.find_package PROPERTIES LABELS consumer TIMEOUT 600)
endif()
