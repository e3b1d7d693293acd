fbrl_add_test(fbrl_planning_tests
  SOURCES
    planning_smoke_test.cpp
  DEPENDS fbrl::planning)
