fbrl_add_module(planning
  SOURCES
    src/tabular_counts.cpp
    src/factored_model.cpp
    src/fba_pomcp.cpp
    src/agents.cpp
    src/rollout.cpp
  DEPENDS fbrl::inference fbrl::bn)
