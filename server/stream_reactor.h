#pragma once
// StreamSamples: header, frame batches; the job is queued when the client closes the stream.

#include "service.h"

namespace mocapnoise::server {

grpc::ServerReadReactor<v1::StreamSamplesRequest>* NewStreamReactor(
    NoiseAnalysisServiceImpl& s, grpc::CallbackServerContext* ctx, v1::Job* out);

}  // namespace mocapnoise::server
