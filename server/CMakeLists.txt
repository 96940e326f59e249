# mocapnoise_server: everything of mocapnoised except main(), so tests can link it.
add_library(mocapnoise_server STATIC
  accept_guard.cc
  admin_token.cc
  auth.cc
  block_spooler.cc
  baseline_call.cc
  compare_call.cc
  config.cc
  convert.cc
  crash_blame.cc
  data_dir_lock.cc
  disk_reserve.cc
  dynamic_cost.cc
  error_status.cc
  executor.cc
  block_cache.cc
  frame_blocks.cc
  memory_budget.cc
  frames_file.cc
  health_port.cc
  job_analysis.cc
  jobs.cc
  listener_watch.cc
  metrics.cc
  job_watchers.cc
  job_study.cc
  require_role.cc
  baseline_members.cc
  room_baseline.cc
  baseline_members.cc
  service.cc
  spool_file.cc
  stream_reactor.cc
  upload_reactor.cc
  upload_admission.cc
  without_reflection.cc
  store/job_state.cc
  store/sqlite_job_store.cc
  store/sqlite_read_pool.cc
  store/sqlite_connection.cc
  store/sqlite_monitor_store.cc
  store/pg_monitor_store.cc
  thread_priority.cc
  store/pg_job_store.cc
  store/pg_schema.cc
  web/web_asset_lookup.cc
  web/web_auth.cc
  web/web_compress.cc
  web/web_connections.cc
  web/web_downloads.cc
  web/web_error_page.cc
  web/web_jobs_api.cc
  web/web_login_throttle.cc
  web/web_server.cc
  web/web_query.cc
  web/web_session.cc
  web/web_study.cc
  web/web_upload.cc
  ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cc)
# The web interface's pages, scripts and style, compiled in (cmake/embed_web_assets.cmake).
file(GLOB web_assets CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/web/assets/*)
list(SORT web_assets)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cc
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/web_assets.cc -DASSETS=${CMAKE_CURRENT_SOURCE_DIR}/web/assets
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_web_assets.cmake
  DEPENDS ${web_assets} ${PROJECT_SOURCE_DIR}/cmake/embed_web_assets.cmake
  COMMENT "Embedding the web interface's assets"
  VERBATIM)
target_include_directories(mocapnoise_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mocapnoise_server
  PUBLIC mocapnoise_api mocapnoise_proto mocapnoise_health_proto mocapnoise_report mocapnoise_plot gRPC::grpc++ SQLite::SQLite3 spdlog::spdlog
  PRIVATE OpenSSL::Crypto Threads::Threads prometheus-cpp::core PkgConfig::HTTPLIB PkgConfig::PQXX PostgreSQL::PostgreSQL
          ZLIB::ZLIB)
mocapnoise_apply_warnings(mocapnoise_server)
mocapnoise_apply_sanitizers(mocapnoise_server)

add_executable(mocapnoised main.cc)
target_link_libraries(mocapnoised PRIVATE mocapnoise_server gRPC::grpc++_reflection CLI11::CLI11)
mocapnoise_apply_warnings(mocapnoised)
mocapnoise_apply_sanitizers(mocapnoised)
install(TARGETS mocapnoised RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
