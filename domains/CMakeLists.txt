fbrl_add_module(domains
  SOURCES
    src/domains.cpp
  DEPENDS fbrl::bn)
