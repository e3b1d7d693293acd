fbrl_add_test(fbrl_domains_tests
  SOURCES
    domains_smoke_test.cpp
  DEPENDS fbrl::domains)
