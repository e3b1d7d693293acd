fbrl_add_test(fbrl_bn_tests
  SOURCES
    bn_smoke_test.cpp
    core_test.cpp
    dirichlet_test.cpp
    score_test.cpp
    proposal_test.cpp
    mcmc_test.cpp
    search_test.cpp
    order_mcmc_test.cpp
    io_test.cpp
  DEPENDS fbrl::bn)
target_compile_definitions(fbrl_bn_tests PRIVATE
  FBRL_BN_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
