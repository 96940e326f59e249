set(client_sources
  main.cc
  command_table.cc
  local_input.cc
  recording_options.cc
  analyze_command.cc
  inspect_command.cc
  simulate_command.cc
  plot.cc
  table.cc)
if(MOCAPNOISE_BUILD_SERVICE)
  list(APPEND client_sources
    client.cc
    job_output.cc
    job_wait.cc
    request_args.cc
    upload.cc
    stream.cc
    watch_dir.cc
    query_commands.cc)
endif()
add_executable(mocapnoise ${client_sources})
target_link_libraries(mocapnoise PRIVATE mocapnoise_report CLI11::CLI11 nlohmann_json::nlohmann_json)
if(MOCAPNOISE_BUILD_SERVICE)
  target_link_libraries(mocapnoise PRIVATE mocapnoise_api mocapnoise_health_proto)
  target_compile_definitions(mocapnoise PRIVATE MOCAPNOISE_WITH_REMOTE=1)
endif()
mocapnoise_apply_warnings(mocapnoise)
mocapnoise_apply_sanitizers(mocapnoise)
install(TARGETS mocapnoise RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
