# libFuzzer targets for the file readers (FBRL_FUZZ=ON with clang; see docs/bn.md).
#
#   cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Debug \
#         -DFBRL_FUZZ=ON -DFBRL_BUILD_TESTS=ON
#   cmake --build build-fuzz --target fbrl_fuzzers      # every fuzzer, nothing else
#   cmake --build build-fuzz --target fbrl_fuzz_run     # every fuzzer for FBRL_FUZZ_SECONDS
#   ctest --test-dir build-fuzz -L fuzz                 # every seed input once (regression)
#
# Each fuzzer links instrumented copies of the modules it needs (fbrl_<module>_fuzz, built from the
# module's own sources with coverage, ASan and UBSan), starts from the seed corpus
# tests/fuzz/corpus_<name>/ of fuzz_<name> (the layout .ci/run expects) and keeps what it finds in
# the build tree, never in the seed folder. Adding a fuzzer is one line:
#   fbrl_add_fuzzer(fuzz_<name> SOURCE <file.cpp> CORPUS corpus_<name> MODULES <module>... [DICT <file>])
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "FBRL_FUZZ needs clang (configure with -DCMAKE_CXX_COMPILER=clang++): "
    "no fuzz targets")
  return()
endif()

set(FBRL_FUZZ_SECONDS 30 CACHE STRING "Seconds each fuzzer runs in the fbrl_fuzz_run target")
set(fbrl_fuzz_sanitizers -fsanitize=address,undefined -fno-sanitize-recover=undefined
  -fno-omit-frame-pointer -g)
add_custom_target(fbrl_fuzz_run)
# Every fuzzer executable and nothing else (the plain modules of this build tree are not needed).
add_custom_target(fbrl_fuzzers)

# fbrl_fuzz_module(<module>): the instrumented copy fbrl_<module>_fuzz of fbrl::<module>, linking
# the instrumented copies of the fbrl modules it links.
function(fbrl_fuzz_module module)
  if(TARGET fbrl_${module}_fuzz)
    return()
  endif()
  get_target_property(sources fbrl_${module} SOURCES)
  get_target_property(source_dir fbrl_${module} SOURCE_DIR)
  set(absolute_sources)
  foreach(source IN LISTS sources)
    if(IS_ABSOLUTE "${source}")
      list(APPEND absolute_sources "${source}")
    else()
      list(APPEND absolute_sources "${source_dir}/${source}")
    endif()
  endforeach()
  get_target_property(libs fbrl_${module} LINK_LIBRARIES)
  set(mapped)
  foreach(lib IN LISTS libs)
    if(lib MATCHES "^fbrl::(.+)$")
      set(dependency "${CMAKE_MATCH_1}")
      fbrl_fuzz_module(${dependency})
      list(APPEND mapped fbrl_${dependency}_fuzz)
    elseif(lib)
      list(APPEND mapped ${lib})
    endif()
  endforeach()
  add_library(fbrl_${module}_fuzz STATIC ${absolute_sources})
  target_compile_features(fbrl_${module}_fuzz PUBLIC cxx_std_20)
  target_include_directories(fbrl_${module}_fuzz PUBLIC
    $<TARGET_PROPERTY:fbrl_${module},INTERFACE_INCLUDE_DIRECTORIES>)
  target_link_libraries(fbrl_${module}_fuzz PUBLIC ${mapped})
  target_compile_options(fbrl_${module}_fuzz PRIVATE -fsanitize=fuzzer-no-link
    ${fbrl_fuzz_sanitizers})
endfunction()

# fbrl_add_fuzzer(<name> SOURCE <file> CORPUS <seed dir> MODULES <module>... [DICT <file>])
function(fbrl_add_fuzzer name)
  cmake_parse_arguments(ARG "" "SOURCE;CORPUS;DICT" "MODULES" ${ARGN})
  add_executable(${name} ${ARG_SOURCE})
  add_dependencies(fbrl_fuzzers ${name})
  foreach(module IN LISTS ARG_MODULES)
    fbrl_fuzz_module(${module})
    target_link_libraries(${name} PRIVATE fbrl_${module}_fuzz)
  endforeach()
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer ${fbrl_fuzz_sanitizers})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  set(seeds "${CMAKE_CURRENT_SOURCE_DIR}/${ARG_CORPUS}")
  set(found "${CMAKE_CURRENT_BINARY_DIR}/found-${name}")
  set(dict_arg)
  if(ARG_DICT)
    set(dict_arg "-dict=${CMAKE_CURRENT_SOURCE_DIR}/${ARG_DICT}")
  endif()
  add_custom_target(run_${name}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${found}
    COMMAND $<TARGET_FILE:${name}> -max_total_time=${FBRL_FUZZ_SECONDS} -timeout=10
      -rss_limit_mb=2048 -print_final_stats=1 ${dict_arg} ${found} ${seeds}
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    USES_TERMINAL
    COMMENT "fuzzing ${name} for ${FBRL_FUZZ_SECONDS} s")
  add_dependencies(fbrl_fuzz_run run_${name})
  if(FBRL_BUILD_TESTS)
    add_test(NAME fuzz.${name}.seeds COMMAND ${name} -runs=0 ${seeds})
    set_tests_properties(fuzz.${name}.seeds PROPERTIES LABELS fuzz)
  endif()
endfunction()

fbrl_add_fuzzer(fuzz_bif SOURCE fuzz_bif.cpp CORPUS corpus_bif MODULES bn DICT bif.dict)
fbrl_add_fuzzer(fuzz_csv SOURCE fuzz_csv.cpp CORPUS corpus_csv MODULES bn)
fbrl_add_fuzzer(fuzz_structure SOURCE fuzz_structure.cpp CORPUS corpus_structure MODULES bn)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_pomdp.cpp)
  fbrl_add_fuzzer(fuzz_pomdp SOURCE fuzz_pomdp.cpp CORPUS corpus_pomdp MODULES domains)
endif()
fbrl_add_fuzzer(fuzz_pomdpx SOURCE fuzz_pomdpx.cpp CORPUS corpus_pomdpx MODULES domains)

# The experiment folder's files (config.json, runs/run-*.jsonl) through the resume and merge code
# of apps/experiment. The fuzz preset builds no applications, so the instrumented copy of that
# library is assembled here from its sources (every file of apps/experiment and the shared atomic
# writer), with a fixed revision header.
find_package(nlohmann_json 3 CONFIG)
if(nlohmann_json_FOUND)
  file(GLOB fbrl_experiment_fuzz_sources CONFIGURE_DEPENDS
    ${PROJECT_SOURCE_DIR}/apps/experiment/*.cpp)
  set(revision_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
  file(WRITE ${revision_dir}/fbrl_git_revision.hpp
    "#pragma once\n#define FBRL_GIT_REVISION \"fuzz\"\n")
  fbrl_fuzz_module(planning)
  find_package(Threads REQUIRED)
  add_library(fbrl_experiment_fuzz STATIC ${fbrl_experiment_fuzz_sources}
    ${PROJECT_SOURCE_DIR}/apps/atomic_file.cpp)
  target_compile_features(fbrl_experiment_fuzz PUBLIC cxx_std_20)
  target_include_directories(fbrl_experiment_fuzz PUBLIC ${PROJECT_SOURCE_DIR}/apps
    PRIVATE ${revision_dir})
  target_compile_definitions(fbrl_experiment_fuzz PRIVATE FBRL_HAVE_TBB=0)
  target_link_libraries(fbrl_experiment_fuzz PUBLIC fbrl_planning_fuzz fbrl_domains_fuzz
    fbrl_inference_fuzz fbrl_bn_fuzz nlohmann_json::nlohmann_json Boost::headers Threads::Threads)
  target_compile_options(fbrl_experiment_fuzz PRIVATE -fsanitize=fuzzer-no-link
    ${fbrl_fuzz_sanitizers})
  fbrl_add_fuzzer(fuzz_experiment SOURCE fuzz_experiment.cpp CORPUS corpus_experiment MODULES)
  target_link_libraries(fuzz_experiment PRIVATE fbrl_experiment_fuzz)
endif()
