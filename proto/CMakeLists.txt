# mocapnoise_proto: generated code of the v1 API only (no hand-written sources), compiled
# without our warning flags. protobuf_generate must run from this directory so the generated
# includes read "mocapnoise/v1/…" (docs/build-notes.md §1.3).
add_library(mocapnoise_proto STATIC mocapnoise/v1/noise_analysis_service.proto)
target_link_libraries(mocapnoise_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(mocapnoise_proto SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET mocapnoise_proto LANGUAGE cpp)
protobuf_generate(TARGET mocapnoise_proto LANGUAGE grpc
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>")
# Sanitized like the code that includes its headers: under ThreadSanitizer protobuf's
# MapFieldBase grows two counters, so a plain pb.cc and an instrumented caller disagree on the
# layout of every message after a map field (Job.labels) and corrupt it.
mocapnoise_apply_sanitizers(mocapnoise_proto)

# grpc.health.v1 client stubs (for `mocapnoise health`), generated from Debian's grpc-proto
# package rather than a copy in this tree.
set(MOCAPNOISE_HEALTH_PROTO_DIR /usr/share/grpc-proto CACHE PATH "Root of grpc/health/v1/health.proto")
set(health_out ${CMAKE_CURRENT_BINARY_DIR}/grpc/health/v1)
add_custom_command(
  OUTPUT ${health_out}/health.pb.cc ${health_out}/health.pb.h
         ${health_out}/health.grpc.pb.cc ${health_out}/health.grpc.pb.h
  COMMAND protobuf::protoc -I ${MOCAPNOISE_HEALTH_PROTO_DIR}
          --cpp_out=${CMAKE_CURRENT_BINARY_DIR} --grpc_out=${CMAKE_CURRENT_BINARY_DIR}
          --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
          ${MOCAPNOISE_HEALTH_PROTO_DIR}/grpc/health/v1/health.proto
  DEPENDS ${MOCAPNOISE_HEALTH_PROTO_DIR}/grpc/health/v1/health.proto
  COMMENT "Generating grpc.health.v1 stubs")
add_library(mocapnoise_health_proto STATIC ${health_out}/health.pb.cc ${health_out}/health.grpc.pb.cc)
target_link_libraries(mocapnoise_health_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(mocapnoise_health_proto SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
mocapnoise_apply_sanitizers(mocapnoise_health_proto)

add_subdirectory(api)
