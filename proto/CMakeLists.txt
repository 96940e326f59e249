# mocapnoise_proto: generated code of the v1 API only (no hand-written sources), compiled
# without our warning flags. protobuf_generate must run from this directory so the generated
# includes read "mocapnoise/v1/…" (SERVICE.md §1.3).
add_library(mocapnoise_proto STATIC mocapnoise/v1/noise_analysis_service.proto)
target_link_libraries(mocapnoise_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(mocapnoise_proto SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET mocapnoise_proto LANGUAGE cpp)
protobuf_generate(TARGET mocapnoise_proto LANGUAGE grpc
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>")
