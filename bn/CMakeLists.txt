fbrl_add_module(bn
  SOURCES
    src/space.cpp
    src/structure.cpp
    src/table.cpp
    src/network.cpp
    src/dataset.cpp
    src/edit.cpp
    src/statistics.cpp
    src/marginal.cpp
    src/score.cpp
    src/structure_prior.cpp
    src/structure_mcmc.cpp
    src/bif.cpp
    src/csv.cpp
  DEPENDS Eigen3::Eigen Boost::headers)
