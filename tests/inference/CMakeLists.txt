fbrl_add_test(fbrl_inference_tests
  SOURCES
    inference_smoke_test.cpp
  DEPENDS fbrl::inference)
