fbrl_add_module(planning
  SOURCES
    src/planning.cpp
  DEPENDS fbrl::inference fbrl::bn)
