# A tiny outside project: one executable links fbrl::bn alone, another fbrl::planning.
# Works against an installed fbrl (find_package) or a source tree (FBRL_SOURCE_DIR, add_subdirectory).
cmake_minimum_required(VERSION 3.25)
project(fbrl_consumer LANGUAGES CXX)

set(FBRL_SOURCE_DIR "" CACHE PATH "Use this fbrl source tree through add_subdirectory")
if(FBRL_SOURCE_DIR)
  set(FBRL_BUILD_TESTS OFF CACHE BOOL "" FORCE)
  set(FBRL_BUILD_BENCHMARKS OFF CACHE BOOL "" FORCE)
  set(FBRL_BUILD_APPS OFF CACHE BOOL "" FORCE)
  add_subdirectory(${FBRL_SOURCE_DIR} fbrl)
else()
  find_package(fbrl 0.1 REQUIRED CONFIG)
endif()

add_executable(consumer_bn consumer_bn.cpp)
target_link_libraries(consumer_bn PRIVATE fbrl::bn)
target_compile_features(consumer_bn PRIVATE cxx_std_20)

add_executable(consumer_planning consumer_planning.cpp)
target_link_libraries(consumer_planning PRIVATE fbrl::planning)
target_compile_features(consumer_planning PRIVATE cxx_std_20)
