# The C++ examples: each a short program commented as a tutorial, linked against the module
# targets only (what a user's project would link), and run by CTest at small settings.

add_executable(example_bn_structure_learning bn_structure_learning.cpp)
target_link_libraries(example_bn_structure_learning PRIVATE fbrl::bn)

add_executable(example_custom_domain custom_domain.cpp)
target_link_libraries(example_custom_domain PRIVATE fbrl::planning fbrl::domains)

add_executable(example_inference_hmm inference_hmm.cpp)
target_link_libraries(example_inference_hmm PRIVATE fbrl::inference)

foreach(example example_bn_structure_learning example_custom_domain example_inference_hmm)
  fbrl_target_defaults(${example})
endforeach()

if(FBRL_BUILD_TESTS)
  # Each run checks its own result and says so through its exit status (see the end of each
  # program).
  add_test(NAME examples.bn_structure_learning
    COMMAND example_bn_structure_learning ${PROJECT_SOURCE_DIR}/tests/bn/data/asia.bif 2000 1)
  add_test(NAME examples.custom_domain COMMAND example_custom_domain 8 50 100 1)
  add_test(NAME examples.inference_hmm COMMAND example_inference_hmm 40 20000 1)
  set_tests_properties(examples.bn_structure_learning examples.custom_domain
    examples.inference_hmm PROPERTIES LABELS examples TIMEOUT 120)
endif()
