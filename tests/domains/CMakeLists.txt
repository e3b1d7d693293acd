fbrl_add_test(fbrl_domains_tests
  SOURCES
    domains_smoke_test.cpp
    factored_domain_test.cpp
    tiger_test.cpp
    collision_avoidance_test.cpp
    gridworld_test.cpp
    prior_counts_test.cpp
    tabular_test.cpp
    conformance_test.cpp
    planning_integration_test.cpp
    flat_pomdp_test.cpp
    pomdp_reader_test.cpp
    pomdpx_test.cpp
    pomdpx_classic_test.cpp
    rocksample_test.cpp
    sysadmin_test.cpp
  DEPENDS fbrl::domains fbrl::planning)
# The PomdpX tests read the seed files of the PomdpX fuzzer.
target_compile_definitions(fbrl_domains_tests PRIVATE FBRL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
