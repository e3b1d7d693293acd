cmake_minimum_required(VERSION 3.25)

project(fbrl
  VERSION 0.1.0
  DESCRIPTION "Bayesian reinforcement learning in factored POMDPs (FBA-POMDP)"
  LANGUAGES CXX)

# Options. Each one is read only through target_* commands below; nothing global.
option(FBRL_BUILD_TESTS "Build the GoogleTest suites and register them with CTest" ON)
option(FBRL_BUILD_EXAMPLES
  "Build the C++ examples in examples/cpp (and run them with the tests)" ${FBRL_BUILD_TESTS})
option(FBRL_BUILD_BENCHMARKS "Build the Google Benchmark micro-benchmarks in bench/micro" ON)
option(FBRL_BUILD_APPS "Build the fbrl command-line front end (needs CLI11 and nlohmann-json)" ON)
option(FBRL_WITH_TBB "Use oneTBB for parallel runs, chains and particle batches" ON)
option(FBRL_SANITIZE "Instrument every fbrl target with AddressSanitizer and UBSan" OFF)
option(FBRL_WERROR "Treat compiler warnings as errors" OFF)
option(FBRL_FUZZ "Build libFuzzer targets for the file readers (needs clang)" OFF)
option(FBRL_PRECOMPILED_HEADERS
  "Precompile the heavy third-party headers of the tests, the apps and the Python module" ON)
option(FBRL_BUILD_PYTHON
  "Build the Python package fbrl (pybind11 + numpy; built when they and the apps are found)" ON)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(FbrlHelpers)
include(FbrlDocs)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Eigen3 3.4 REQUIRED CONFIG)
find_package(Boost 1.74 REQUIRED CONFIG)
find_package(pugixml 1.13 REQUIRED CONFIG)
if(FBRL_WITH_TBB)
  find_package(TBB REQUIRED CONFIG)
endif()

add_subdirectory(bn)
add_subdirectory(inference)
add_subdirectory(domains)
add_subdirectory(planning)

if(FBRL_BUILD_APPS)
  find_package(CLI11 REQUIRED CONFIG)
  find_package(nlohmann_json 3 REQUIRED CONFIG)
  add_subdirectory(apps)
endif()

if(FBRL_BUILD_TESTS)
  enable_testing()
endif()

# The Python package: needs the experiment runner (apps) and is left out under sanitizers (an
# instrumented extension needs the sanitizer runtime preloaded into the interpreter; see
# docs/python.md). python/CMakeLists.txt turns it off with a message when pybind11, Python's
# headers or numpy are missing.
set(FBRL_PYTHON_ENABLED OFF)
if(FBRL_BUILD_PYTHON AND FBRL_BUILD_APPS AND NOT FBRL_SANITIZE)
  add_subdirectory(python)
endif()

if(FBRL_BUILD_TESTS)
  find_package(GTest REQUIRED CONFIG)
  add_subdirectory(tests)
endif()

if(FBRL_BUILD_EXAMPLES)
  add_subdirectory(examples/cpp)
endif()

if(FBRL_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED CONFIG)
  add_subdirectory(bench/micro)
endif()

if(FBRL_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

fbrl_add_docs_target()
fbrl_install_package()
fbrl_print_summary()
