fbrl_add_module(bn
  SOURCES
    src/space.cpp
  DEPENDS Eigen3::Eigen Boost::headers)
