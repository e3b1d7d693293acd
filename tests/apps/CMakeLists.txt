# Command-line tests run the installed-in-tree fbrl binary.

# The experiment runner (apps/experiment): its library functions directly, and the fbrl binary.
if(TARGET fbrl_experiment)
  fbrl_add_test(fbrl_experiment_tests
    SOURCES
      experiment_test.cpp
      experiment_cli_test.cpp
      prior_file_test.cpp
      reliability_test.cpp
      reliability_cli_test.cpp
      atomic_file_test.cpp
      files_cli_test.cpp
    DEPENDS fbrl_experiment)
  target_compile_definitions(fbrl_experiment_tests PRIVATE FBRL_EXE="$<TARGET_FILE:fbrl>")
  add_dependencies(fbrl_experiment_tests fbrl)
  fbrl_precompile_headers(fbrl_experiment_tests <nlohmann/json.hpp>)
endif()

# `fbrl bn score|sample|mcmc`: runs the fbrl binary on files the tests write (bn_cli_test.cpp).
fbrl_add_test(fbrl_bn_cli_tests
  SOURCES
    bn_cli_test.cpp
    bn_learn_cli_test.cpp
  DEPENDS fbrl::bn nlohmann_json::nlohmann_json)
target_compile_definitions(fbrl_bn_cli_tests PRIVATE
  FBRL_EXE="$<TARGET_FILE:fbrl>"
  FBRL_BN_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/bn/data"
  FBRL_BN_CLI_WORK_DIR="${CMAKE_CURRENT_BINARY_DIR}/bn-cli-work")
add_dependencies(fbrl_bn_cli_tests fbrl)
fbrl_precompile_headers(fbrl_bn_cli_tests <nlohmann/json.hpp>)
add_test(NAME bn_cli.help COMMAND fbrl bn --help)
set_tests_properties(bn_cli.help PROPERTIES PASS_REGULAR_EXPRESSION "score" LABELS fbrl_bn_cli_tests)
add_test(NAME bn_cli.missing_file_exit_code
  COMMAND fbrl bn score --data /nonexistent.csv --structure /nonexistent.txt)
set_tests_properties(bn_cli.missing_file_exit_code PROPERTIES WILL_FAIL TRUE LABELS fbrl_bn_cli_tests)
