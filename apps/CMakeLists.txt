add_executable(fbrl
  main.cpp
  bn_commands.cpp
  experiment_commands.cpp)
target_link_libraries(fbrl PRIVATE fbrl::planning fbrl::domains fbrl::inference fbrl::bn
  CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(fbrl PRIVATE FBRL_VERSION_STRING="${PROJECT_VERSION}")
fbrl_target_defaults(fbrl)
install(TARGETS fbrl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
