# The v1 gRPC API (mocapnoise.v1) arrives with the service issue; nothing is generated yet.
