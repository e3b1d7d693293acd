fbrl_add_module(domains
  SOURCES
    src/factored_domain.cpp
    src/tiger.cpp
    src/collision_avoidance.cpp
    src/gridworld.cpp
    src/rocksample.cpp
    src/sysadmin.cpp
    src/tabular.cpp
    src/conformance.cpp
    src/presets.cpp
    src/simulator.cpp
    src/flat_pomdp.cpp
    src/pomdp_reader.cpp
    src/pomdpx_reader.cpp
    src/pomdpx_writer.cpp
    src/prior_spec.cpp
  DEPENDS fbrl::bn
  PRIVATE_DEPENDS pugixml::pugixml)
