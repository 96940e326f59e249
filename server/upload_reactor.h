#pragma once
// UploadRecording: header, chunks, trailer. Resumable; bytes are hashed, written and fsynced
// on the service's disk threads.

#include "service.h"

namespace mocapnoise::server {

grpc::ServerReadReactor<v1::UploadRecordingRequest>* NewUploadReactor(
    NoiseAnalysisServiceImpl& s, grpc::CallbackServerContext* ctx, v1::Job* out);

}  // namespace mocapnoise::server
