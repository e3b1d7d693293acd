# One Google Benchmark executable per module: bench/micro/<module>_bench*.cpp.
foreach(module bn inference planning domains)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}_bench*.cpp)
  if(sources)
    fbrl_add_bench(fbrl_${module}_bench SOURCES ${sources}
      DEPENDS fbrl::planning fbrl::domains fbrl::inference fbrl::bn)
  endif()
endforeach()
