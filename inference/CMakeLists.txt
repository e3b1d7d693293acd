set(_fbrl_inference_deps fbrl::bn)
if(FBRL_WITH_TBB)
  list(APPEND _fbrl_inference_deps TBB::tbb)
endif()
fbrl_add_module(inference
  SOURCES
    src/inference.cpp
  DEPENDS ${_fbrl_inference_deps})
if(FBRL_WITH_TBB)
  target_compile_definitions(fbrl_inference PUBLIC FBRL_WITH_TBB=1)
endif()
