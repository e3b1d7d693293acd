fbrl_add_test(fbrl_planning_tests
  SOURCES
    planning_smoke_test.cpp
    pomcp_test.cpp
    ba_pomcp_test.cpp
    ba_memory_test.cpp
    ba_filter_test.cpp
    own_model_example_test.cpp
    fba_pomcp_test.cpp
    agents_test.cpp
    large_domains_test.cpp
    domain_symmetries_test.cpp
    rollout_test.cpp
  DEPENDS fbrl::planning fbrl::domains)
