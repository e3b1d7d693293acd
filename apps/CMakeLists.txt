add_executable(fbrl
  main.cpp
  bn_commands.cpp
  bn_cli_util.cpp
  bn_learn_commands.cpp
  experiment_commands.cpp)
target_link_libraries(fbrl PRIVATE fbrl::planning fbrl::domains fbrl::inference fbrl::bn
  CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(fbrl PRIVATE FBRL_VERSION_STRING="${PROJECT_VERSION}")
fbrl_target_defaults(fbrl)
fbrl_precompile_headers(fbrl <CLI/CLI.hpp> <nlohmann/json.hpp> <string> <vector>)

# The experiment runner (`fbrl run|merge|plot|reproduce`) as a library, so that its tests can
# drive it directly (tests/apps/experiment*_test.cpp). Not installed.
find_package(Git QUIET)
# The git revision written into config.json is read at every build, not at configure time, so a
# commit after configuring is still reported right.
set(_fbrl_revision_header ${CMAKE_CURRENT_BINARY_DIR}/generated/fbrl_git_revision.hpp)
add_custom_target(fbrl_git_revision
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${_fbrl_revision_header}
    -DGIT_EXECUTABLE=${GIT_EXECUTABLE} -P ${PROJECT_SOURCE_DIR}/cmake/FbrlGitRevision.cmake
  BYPRODUCTS ${_fbrl_revision_header}
  COMMENT "Reading the git revision"
  VERBATIM)
add_library(fbrl_experiment STATIC
  atomic_file.cpp
  experiment/params.cpp
  experiment/registry.cpp
  experiment/prior_file.cpp
  experiment/test_models.cpp
  experiment/stats.cpp
  experiment/results.cpp
  experiment/runner.cpp
  experiment/plot.cpp
  experiment/presets.cpp
  experiment/reproduce.cpp)
target_include_directories(fbrl_experiment PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
add_dependencies(fbrl_experiment fbrl_git_revision)
target_link_libraries(fbrl_experiment PUBLIC fbrl::planning fbrl::domains fbrl::inference
  fbrl::bn nlohmann_json::nlohmann_json PRIVATE Boost::headers)
set_source_files_properties(experiment/results.cpp PROPERTIES COMPILE_DEFINITIONS
  "FBRL_VERSION_STRING=\"${PROJECT_VERSION}\"")
if(TARGET TBB::tbb)
  target_link_libraries(fbrl_experiment PRIVATE TBB::tbb)
  target_compile_definitions(fbrl_experiment PRIVATE FBRL_HAVE_TBB=1)
else()
  find_package(Threads REQUIRED)
  target_link_libraries(fbrl_experiment PRIVATE Threads::Threads)
  target_compile_definitions(fbrl_experiment PRIVATE FBRL_HAVE_TBB=0)
endif()
fbrl_target_defaults(fbrl_experiment)
fbrl_precompile_headers(fbrl_experiment <nlohmann/json.hpp> <string> <vector>)
target_link_libraries(fbrl PRIVATE fbrl_experiment)
install(TARGETS fbrl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
