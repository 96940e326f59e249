#!/usr/bin/env bash
# Generates the Python stubs of the v1 API and of grpc.health.v1 into OUT (default
# client/python/gen) with Debian's protoc and grpc_python_plugin (python3-grpc-tools is too old).
set -euo pipefail
here="$(cd "$(dirname "$0")/../.." && pwd)"
out="${1:-$here/client/python/gen}"
mkdir -p "$out"
protoc -I "$here/proto" --python_out="$out" --grpc_out="$out" \
  --plugin=protoc-gen-grpc=/usr/bin/grpc_python_plugin \
  "$here/proto/mocapnoise/v1/noise_analysis_service.proto"
# -I at the health directory makes a top-level health_pb2; a grpc/health/v1 package would
# shadow the grpc module itself.
protoc -I /usr/share/grpc-proto/grpc/health/v1 --python_out="$out" --grpc_out="$out" \
  --plugin=protoc-gen-grpc=/usr/bin/grpc_python_plugin \
  /usr/share/grpc-proto/grpc/health/v1/health.proto
# Server reflection (v1alpha, what gRPC 1.51 serves), for tools and the tests.
protoc -I /usr/share/grpc-proto/grpc/reflection/v1alpha --python_out="$out" --grpc_out="$out" \
  --plugin=protoc-gen-grpc=/usr/bin/grpc_python_plugin \
  /usr/share/grpc-proto/grpc/reflection/v1alpha/reflection.proto
