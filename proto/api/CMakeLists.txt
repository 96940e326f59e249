# mocapnoise_api: hand-written code shared by the server and the CLI's remote commands (beside
# the generated mocapnoise_proto, so edits here do not recompile generated code): digests, and
# the conversions between v1 messages and core types that both sides need.
add_library(mocapnoise_api STATIC
  check_json.cc
  digest.cc
  heap_tuning.cc
  job_state.cc
  loopback.cc
  recording_format.cc
  spec.cc
  status_code.cc
  timestamp.cc)
target_include_directories(mocapnoise_api PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(mocapnoise_api PUBLIC mocapnoise_proto mocapnoise_report PRIVATE OpenSSL::Crypto)
mocapnoise_apply_warnings(mocapnoise_api)
mocapnoise_apply_sanitizers(mocapnoise_api)
