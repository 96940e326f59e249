set(client_sources
  main.cc
  command_table.cc
  local_input.cc
  request_args.cc
  output_args.cc
  recording_options.cc
  analyze_command.cc
  inspect_command.cc
  simulate_command.cc
  compare_command.cc
  noisemap_command.cc
  table.cc
  channel_summary.cc)
if(MOCAPNOISE_BUILD_SERVICE)
  list(APPEND client_sources
    client.cc
    job_output.cc
    job_wait.cc
    upload.cc
    stream.cc
    watch_dir.cc
    query_commands.cc
    baseline_command.cc
    check_output.cc)
endif()
# The SVG plot: client/plot/CMakeLists.txt (mocapnoise_plot, also drawn by the web interface).

add_executable(mocapnoise ${client_sources})
target_link_libraries(mocapnoise PRIVATE mocapnoise_plot mocapnoise_report CLI11::CLI11 nlohmann_json::nlohmann_json)
if(MOCAPNOISE_BUILD_SERVICE)
  target_link_libraries(mocapnoise PRIVATE mocapnoise_api mocapnoise_health_proto)
  target_compile_definitions(mocapnoise PRIVATE MOCAPNOISE_WITH_REMOTE=1)
endif()
mocapnoise_apply_warnings(mocapnoise)
mocapnoise_apply_sanitizers(mocapnoise)
install(TARGETS mocapnoise RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
