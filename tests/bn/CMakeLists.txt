fbrl_add_test(fbrl_bn_tests
  SOURCES
    bn_smoke_test.cpp
  DEPENDS fbrl::bn)
