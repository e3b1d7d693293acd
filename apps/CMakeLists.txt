add_executable(fbrl
  main.cpp
  bn_commands.cpp
  experiment_commands.cpp)
target_link_libraries(fbrl PRIVATE fbrl::planning fbrl::domains fbrl::inference fbrl::bn
  CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(fbrl PRIVATE FBRL_VERSION_STRING="${PROJECT_VERSION}")
fbrl_target_defaults(fbrl)

# The experiment runner (`fbrl run|merge|plot|reproduce`) as a library, so that its tests can
# drive it directly (tests/apps/experiment*_test.cpp). Not installed.
find_package(Git QUIET)
set(FBRL_GIT_REVISION "unknown")
if(GIT_FOUND)
  # Read at configure time: reconfigure to refresh it after a commit.
  execute_process(COMMAND ${GIT_EXECUTABLE} --no-optional-locks describe --always --dirty
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    OUTPUT_VARIABLE _fbrl_git_revision OUTPUT_STRIP_TRAILING_WHITESPACE
    ERROR_QUIET RESULT_VARIABLE _fbrl_git_result)
  if(_fbrl_git_result EQUAL 0 AND NOT _fbrl_git_revision STREQUAL "")
    set(FBRL_GIT_REVISION "${_fbrl_git_revision}")
  endif()
endif()
add_library(fbrl_experiment STATIC
  experiment/params.cpp
  experiment/registry.cpp
  experiment/test_models.cpp
  experiment/stats.cpp
  experiment/results.cpp
  experiment/runner.cpp
  experiment/plot.cpp
  experiment/presets.cpp
  experiment/reproduce.cpp)
target_include_directories(fbrl_experiment PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fbrl_experiment PUBLIC fbrl::planning fbrl::domains fbrl::inference
  fbrl::bn nlohmann_json::nlohmann_json PRIVATE Boost::headers)
set_source_files_properties(experiment/results.cpp PROPERTIES COMPILE_DEFINITIONS
  "FBRL_VERSION_STRING=\"${PROJECT_VERSION}\";FBRL_GIT_REVISION=\"${FBRL_GIT_REVISION}\"")
if(TARGET TBB::tbb)
  target_link_libraries(fbrl_experiment PRIVATE TBB::tbb)
  target_compile_definitions(fbrl_experiment PRIVATE FBRL_HAVE_TBB=1)
else()
  find_package(Threads REQUIRED)
  target_link_libraries(fbrl_experiment PRIVATE Threads::Threads)
  target_compile_definitions(fbrl_experiment PRIVATE FBRL_HAVE_TBB=0)
endif()
fbrl_target_defaults(fbrl_experiment)
target_link_libraries(fbrl PRIVATE fbrl_experiment)
install(TARGETS fbrl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
