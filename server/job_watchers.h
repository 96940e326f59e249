#pragma once
// WatchJob (the job now, then coalesced changes until a final state) and WaitJob (the job at
// a final state or at the timeout).

#include "service.h"

namespace mocapnoise::server {

grpc::ServerWriteReactor<v1::JobEvent>* NewWatchReactor(NoiseAnalysisServiceImpl& s,
                                                        grpc::CallbackServerContext* ctx,
                                                        const std::string& name);
grpc::ServerUnaryReactor* NewWaitReactor(NoiseAnalysisServiceImpl& s,
                                         grpc::CallbackServerContext* ctx,
                                         const v1::WaitJobRequest& req, v1::Job* out);

}  // namespace mocapnoise::server
