# Helpers shared by every fbrl module. Only target_* commands: nothing here touches global state,
# so a project that pulls fbrl in with add_subdirectory keeps its own settings.
include_guard(GLOBAL)
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# Warnings, warnings-as-errors and sanitizers for one target (never for consumers).
function(fbrl_target_defaults target)
  target_compile_features(${target} PUBLIC cxx_std_20)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
      -Wno-sign-conversion)
    if(FBRL_WERROR)
      target_compile_options(${target} PRIVATE -Werror)
    endif()
    if(FBRL_SANITIZE)
      target_compile_options(${target} PRIVATE -fsanitize=address,undefined
        -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
      target_link_options(${target} PUBLIC -fsanitize=address,undefined)
    endif()
  endif()
endfunction()

# Precompiled third-party headers for a target that is not installed (tests, apps, the Python
# module): the libraries themselves never use them, so a consumer's build sees plain headers.
function(fbrl_precompile_headers target)
  if(FBRL_PRECOMPILED_HEADERS)
    target_precompile_headers(${target} PRIVATE ${ARGN})
  endif()
endfunction()

# fbrl_add_module(NAME SOURCES ... DEPENDS ...): library fbrl_NAME, alias fbrl::NAME,
# headers in NAME/include, namespace fbrl::NAME, exported as fbrl::NAME.
function(fbrl_add_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPENDS;PRIVATE_DEPENDS" ${ARGN})
  add_library(fbrl_${name} ${ARG_SOURCES})
  add_library(fbrl::${name} ALIAS fbrl_${name})
  set_target_properties(fbrl_${name} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME fbrl_${name}
    POSITION_INDEPENDENT_CODE ON)
  target_include_directories(fbrl_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(fbrl_${name} PUBLIC ${ARG_DEPENDS} PRIVATE ${ARG_PRIVATE_DEPENDS})
  fbrl_target_defaults(fbrl_${name})
  install(TARGETS fbrl_${name} EXPORT fbrlTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()

# fbrl_add_test(NAME SOURCES ... DEPENDS ...): one GoogleTest executable, discovered by CTest.
function(fbrl_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPENDS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPENDS} fbrl_test_main GTest::gtest GTest::gmock)
  fbrl_target_defaults(${name})
  fbrl_precompile_headers(${name} <gtest/gtest.h> <gmock/gmock.h> <vector> <string> <cmath>)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${name})
endfunction()

# fbrl_add_bench(NAME SOURCES ... DEPENDS ...): one Google Benchmark executable.
function(fbrl_add_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPENDS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPENDS} benchmark::benchmark_main)
  fbrl_target_defaults(${name})
endfunction()

function(fbrl_install_package)
  install(EXPORT fbrlTargets NAMESPACE fbrl:: FILE fbrlTargets.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fbrl)
  configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/fbrlConfig.cmake.in
    ${PROJECT_BINARY_DIR}/fbrlConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fbrl)
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/fbrlConfigVersion.cmake
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/fbrlConfig.cmake ${PROJECT_BINARY_DIR}/fbrlConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fbrl)
endfunction()

function(fbrl_print_summary)
  message(STATUS "")
  message(STATUS "fbrl ${PROJECT_VERSION} configuration")
  message(STATUS "  build type ............ ${CMAKE_BUILD_TYPE}")
  message(STATUS "  compiler .............. ${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")
  message(STATUS "  install prefix ........ ${CMAKE_INSTALL_PREFIX}")
  message(STATUS "  Eigen ................. ${Eigen3_VERSION}")
  message(STATUS "  Boost ................. ${Boost_VERSION}")
  message(STATUS "  FBRL_WITH_TBB ......... ${FBRL_WITH_TBB} ${TBB_VERSION}")
  message(STATUS "  FBRL_BUILD_TESTS ...... ${FBRL_BUILD_TESTS}")
  message(STATUS "  FBRL_BUILD_EXAMPLES ... ${FBRL_BUILD_EXAMPLES}")
  message(STATUS "  FBRL_BUILD_BENCHMARKS . ${FBRL_BUILD_BENCHMARKS}")
  message(STATUS "  FBRL_BUILD_APPS ....... ${FBRL_BUILD_APPS}")
  message(STATUS "  FBRL_SANITIZE ......... ${FBRL_SANITIZE}")
  message(STATUS "  FBRL_WERROR ........... ${FBRL_WERROR}")
  message(STATUS "  FBRL_FUZZ ............. ${FBRL_FUZZ}")
  message(STATUS "  FBRL_PRECOMPILED_HEADERS ${FBRL_PRECOMPILED_HEADERS}")
  message(STATUS "  FBRL_BUILD_PYTHON ..... ${FBRL_BUILD_PYTHON} (built: ${FBRL_PYTHON_ENABLED})")
  message(STATUS "")
endfunction()
