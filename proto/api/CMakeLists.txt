# mocapnoise_api: hand-written code shared by the server and the CLI's remote commands (beside
# the generated mocapnoise_proto, so edits here do not recompile generated code).
add_library(mocapnoise_api STATIC digest.cc heap_tuning.cc)
target_include_directories(mocapnoise_api PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(mocapnoise_api PUBLIC mocapnoise_proto PRIVATE OpenSSL::Crypto)
mocapnoise_apply_warnings(mocapnoise_api)
mocapnoise_apply_sanitizers(mocapnoise_api)
