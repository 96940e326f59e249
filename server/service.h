#pragma once
// NoiseAnalysisService: thin gRPC callback handlers. They validate, convert, and hand work to
// the store and the worker pool; no analysis runs on an RPC thread.

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <string>

#include "auth.h"
#include "block_cache.h"
#include "executor.h"
#include "jobs.h"
#include "memory_budget.h"
#include "mocapnoise/v1/noise_analysis_service.grpc.pb.h"
#include "require_role.h"
#include "store/job_store.h"
#include "upload_admission.h"

namespace mocapnoise::server {

struct ServiceOptions {
  std::string data_dir;
  // Null: auth off (development on loopback), every caller is admin.
  std::shared_ptr<const TokenTable> tokens;
  uint64_t max_upload_bytes = uint64_t{2} << 30;  // 2 GiB
  uint64_t max_stream_frames = uint64_t{1} << 27;
  // A stream's positions are held in memory until it closes: 8 bytes a value.
  uint64_t max_stream_bytes = uint64_t{1} << 30;
  // All open streams together (their blocks of positions, as mapped).
  uint64_t max_streams_bytes = uint64_t{4} << 30;
  // Blocks of ended streams kept for the next one (block_cache.h), released after
  // stream_cache_idle unused: memory held while idle against the kernel's zero-filling of
  // fresh pages.
  uint64_t stream_cache_bytes = uint64_t{256} << 20;
  std::chrono::milliseconds stream_cache_idle{60000};
  // Declared rates beyond this are refused: windows and buffers are sized from the rate.
  double max_rate_hz = 1e5;
  // An upload or stream that sends nothing this long is ended (it holds a slot and a file).
  std::chrono::milliseconds idle_timeout{60000};
  // Queue bound, calls open at once and the free-disk reserve (see AdmissionLimits).
  int64_t max_queued = 1000;
  int max_uploads = 64;
  int max_uploads_per_room = 16;
  uint64_t min_free_disk_bytes = uint64_t{256} << 20;
  // Unfinished uploads are kept this long for resuming, then deleted.
  int64_t upload_ttl_s = 24 * 3600;
  std::string version = "0.1.0";
  Metrics* metrics = nullptr;  // optional
};

class StreamEstimator;

class NoiseAnalysisServiceImpl final
    : public ::mocapnoise::v1::NoiseAnalysisService::CallbackService {
 public:
  NoiseAnalysisServiceImpl(JobStore& store, JobEvents& events, WorkerPool& pool, Timer& timer,
                           ServiceOptions options);
  ~NoiseAnalysisServiceImpl() override;

  // Start-up housekeeping: removes spool files that no upload or job refers to.
  void SweepSpool(std::chrono::seconds min_age = std::chrono::seconds(0));
  // Removes the spool files (uploads/stream-N.part) of streams whose job is no longer
  // RECEIVING: with a shared store another replica ends the stream of one that died, and its
  // spool stays in a shared data directory. Returns how many were removed.
  int SweepEndedStreams();
  // Deletes uploads that were never finished within upload_ttl_s (their bytes and their row).
  int ExpireUploads();
  // Renews the lease of this process's open streams in a shared store (JobStore::KeepReceiving);
  // a stream whose job another replica ended (CancelJob there, or a rescue after this one's
  // lease ran out) is ended at its next message.
  void KeepStreamsReceiving();
  // A job changed elsewhere (a shared store's notification): if it is a stream open here whose
  // job is no longer RECEIVING, the stream ends at its next message.
  void CheckOpenStream(int64_t job_id);
  // New uploads and streams are refused with UNAVAILABLE from now on (graceful shutdown); open
  // calls may still finish.
  void StartDraining() { draining_ = true; }
  // The end of the drain: streams still open end now with ABORTED, their jobs FAILED (a stream
  // cannot resume), before gRPC cancels their calls.
  void EndOpenStreams();

  grpc::ServerReadReactor<v1::UploadRecordingRequest>* UploadRecording(
      grpc::CallbackServerContext* ctx, v1::Job* response) override;
  grpc::ServerUnaryReactor* GetUpload(grpc::CallbackServerContext* ctx,
                                      const v1::GetUploadRequest* request,
                                      v1::Upload* response) override;
  grpc::ServerReadReactor<v1::StreamSamplesRequest>* StreamSamples(grpc::CallbackServerContext* ctx,
                                                                   v1::Job* response) override;
  grpc::ServerUnaryReactor* GetJob(grpc::CallbackServerContext* ctx,
                                   const v1::GetJobRequest* request, v1::Job* response) override;
  grpc::ServerUnaryReactor* ListJobs(grpc::CallbackServerContext* ctx,
                                     const v1::ListJobsRequest* request,
                                     v1::ListJobsResponse* response) override;
  grpc::ServerWriteReactor<v1::JobEvent>* WatchJob(grpc::CallbackServerContext* ctx,
                                                   const v1::WatchJobRequest* request) override;
  grpc::ServerUnaryReactor* WaitJob(grpc::CallbackServerContext* ctx,
                                    const v1::WaitJobRequest* request, v1::Job* response) override;
  grpc::ServerUnaryReactor* CancelJob(grpc::CallbackServerContext* ctx,
                                      const v1::CancelJobRequest* request,
                                      v1::Job* response) override;
  grpc::ServerUnaryReactor* GetResult(grpc::CallbackServerContext* ctx,
                                      const v1::GetResultRequest* request,
                                      v1::AnalysisResult* response) override;
  grpc::ServerUnaryReactor* GetServerStatus(grpc::CallbackServerContext* ctx,
                                            const v1::GetServerStatusRequest* request,
                                            v1::ServerStatus* response) override;
  grpc::ServerUnaryReactor* CompareJobs(grpc::CallbackServerContext* ctx,
                                        const v1::CompareJobsRequest* request,
                                        v1::Study* response) override;  // compare_call.cc
  // Room baselines: baseline_call.cc.
  grpc::ServerUnaryReactor* CreateBaseline(grpc::CallbackServerContext* ctx,
                                           const v1::CreateBaselineRequest* request,
                                           v1::Baseline* response) override;
  grpc::ServerUnaryReactor* GetBaseline(grpc::CallbackServerContext* ctx,
                                        const v1::GetBaselineRequest* request,
                                        v1::Baseline* response) override;
  grpc::ServerUnaryReactor* ListBaselines(grpc::CallbackServerContext* ctx,
                                          const v1::ListBaselinesRequest* request,
                                          v1::ListBaselinesResponse* response) override;
  grpc::ServerUnaryReactor* DeleteBaseline(grpc::CallbackServerContext* ctx,
                                           const v1::DeleteBaselineRequest* request,
                                           v1::DeleteBaselineResponse* response) override;

  // Shared with the reactors (service.cc).
  JobStore& store() { return store_; }
  JobEvents& events() { return events_; }
  WorkerPool& pool() { return pool_; }
  Timer& timer() { return timer_; }
  StreamEstimator& estimator() { return *estimator_; }
  UploadAdmission& admission() { return admission_; }
  MemoryBudget& stream_memory() { return stream_memory_; }
  BlockCache& stream_blocks() { return stream_blocks_; }
  Executor& disk() { return disk_; }
  const ServiceOptions& options() const { return options_; }
  bool draining() const { return draining_; }
  // Whether a new upload or stream may start: the caller may submit, the server is not
  // draining, and `ticket` got one of the open-call places. OK or the status to finish with.
  grpc::Status OpenSubmission(const Identity& caller, AdmissionTicket& ticket) const {
    if (grpc::Status st = RequireRole(caller, Role::kSubmit); !st.ok()) return st;
    if (draining_) {
      return {grpc::StatusCode::UNAVAILABLE,
              "the server is shutting down; retry on another replica or after it restarts"};
    }
    return ticket.Open();
  }
  Identity Caller(const grpc::ServerContextBase& ctx) const {
    return CallerIdentity(ctx, options_.tokens.get());
  }
  // The job as the caller may see it with role `need`: PERMISSION_DENIED without the role,
  // NOT_FOUND for unknown ids and for other rooms' jobs,
  // UNAVAILABLE / RESOURCE_EXHAUSTED when the store fails (it never throws).
  grpc::Status Visible(const grpc::CallbackServerContext& ctx, const std::string& name,
                       JobRecord* job, Role need = Role::kRead);
  v1::Job ToProto(const JobRecord& job);

 private:
  // The room a baseline call acts on (baseline_call.cc): RoomFor, an admin must name it, and an
  // unknown room is NOT_FOUND.
  grpc::Status BaselineRoom(const Identity& id, const std::string& asked, std::string* room);
  // Answers a unary call on the studies thread (studies and baselines read every member's
  // stored result): `admitted` is the caller's checks, then at most kMaxWaitingStudies are
  // building or waiting (more get RESOURCE_EXHAUSTED), then `work` runs there and its status,
  // or the error it throws (StatusFor), ends the call.
  grpc::ServerUnaryReactor* OnStudiesThread(grpc::CallbackServerContext* ctx, grpc::Status admitted,
                                            std::function<grpc::Status()> work);

  JobStore& store_;
  JobEvents& events_;
  WorkerPool& pool_;
  Timer& timer_;
  ServiceOptions options_;
  // Before the estimator: the stream buffers it holds credit this budget, and give their
  // blocks back to this cache, when destroyed.
  MemoryBudget stream_memory_;  // positions of all open streams (max_streams_bytes)
  BlockCache stream_blocks_;    // of ended streams (stream_cache_bytes)
  std::unique_ptr<StreamEstimator> estimator_;
  UploadAdmission admission_;
  // Upload hashing, writes and fsync; two threads keep one disk busy while one hashes.
  Executor disk_{2};
  std::atomic<bool> draining_{false};
  std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  // Studies waiting for or running on studies_; more are refused (each reads every member's
  // stored result). Last, so queued studies finish while everything they use is alive.
  static constexpr int kMaxWaitingStudies = 8;
  std::atomic<int> studies_waiting_{0};
  Executor studies_{1};
};

}  // namespace mocapnoise::server
