#include "service.h"

#include <spdlog/spdlog.h>

#include <cerrno>
#include <charconv>
#include <filesystem>
#include <set>

#include "call_support.h"
#include "convert.h"
#include "job_watchers.h"
#include "mocapnoise/api/job_state.h"
#include "mocapnoise/report/escape.h"
#include "room_baseline.h"
#include "stream_estimator.h"
#include "stream_reactor.h"
#include "upload_reactor.h"

namespace mocapnoise::server {

namespace fs = std::filesystem;

namespace {

int64_t Count(const std::map<std::string, int64_t>& counts, const char* state) {
  auto it = counts.find(state);
  return it == counts.end() ? 0 : it->second;
}

}  // namespace

NoiseAnalysisServiceImpl::NoiseAnalysisServiceImpl(JobStore& store, JobEvents& events,
                                                   WorkerPool& pool, Timer& timer,
                                                   ServiceOptions options)
    : store_(store),
      events_(events),
      pool_(pool),
      timer_(timer),
      options_(std::move(options)),
      stream_memory_(options_.max_streams_bytes),
      stream_blocks_(options_.stream_cache_bytes, options_.stream_cache_idle),
      estimator_(std::make_unique<StreamEstimator>(events)),
      admission_(AdmissionLimits{options_.max_uploads, options_.max_uploads_per_room,
                                 options_.min_free_disk_bytes, options_.max_queued,
                                 options_.data_dir}) {
  fs::create_directories(fs::path(options_.data_dir) / "uploads");
  fs::create_directories(fs::path(options_.data_dir) / "recordings");
}

NoiseAnalysisServiceImpl::~NoiseAnalysisServiceImpl() = default;

void NoiseAnalysisServiceImpl::SweepSpool(std::chrono::seconds min_age) {
  std::set<std::string> keep;
  for (const UploadRecord& u : store_.ListUploads()) {
    if (u.job_id == 0) keep.insert(fs::path(u.spool_path).lexically_normal().string());
  }
  for (const std::string& p : store_.RecordingPaths()) keep.insert(fs::path(p).lexically_normal());
  int removed = 0;
  for (const char* sub : {"uploads", "recordings"}) {
    for (const auto& e : fs::directory_iterator(fs::path(options_.data_dir) / sub)) {
      std::error_code age_ec;
      auto age = fs::file_time_type::clock::now() - fs::last_write_time(e.path(), age_ec);
      if (age_ec || age < min_age) continue;
      if (!keep.count(e.path().lexically_normal().string())) {
        std::error_code ec;
        fs::remove(e.path(), ec);
        ++removed;
      }
    }
  }
  if (removed) spdlog::info("removed {} spool file(s) that no upload or job refers to", removed);
}

int NoiseAnalysisServiceImpl::SweepEndedStreams() {
  int removed = 0;
  for (const auto& e : fs::directory_iterator(fs::path(options_.data_dir) / "uploads")) {
    const std::string name = e.path().filename().string();
    if (!name.starts_with("stream-") || !name.ends_with(".part")) continue;
    int64_t id = 0;
    const char* first = name.data() + 7;
    const char* last = name.data() + name.size() - 5;
    if (std::from_chars(first, last, id).ptr != last || id <= 0) continue;
    // A stream's job is RECEIVING before its spool is created, and its spool is renamed or
    // removed before the job leaves RECEIVING: no open stream's file is taken.
    const auto job = store_.GetJob(id);
    if (job && job->state == JobState::kReceiving) continue;
    std::error_code ec;
    if (fs::remove(e.path(), ec)) ++removed;
  }
  if (removed) spdlog::info("removed {} spool file(s) of streams that ended", removed);
  return removed;
}

void NoiseAnalysisServiceImpl::KeepStreamsReceiving() {
  try {
    for (int64_t id : store_.KeepReceiving(estimator_->OpenJobs())) CheckOpenStream(id);
  } catch (const std::exception& e) {
    spdlog::warn("renewing the leases of open streams failed: {}", e.what());
  }
}

void NoiseAnalysisServiceImpl::CheckOpenStream(int64_t job_id) {
  if (!estimator_->FramesReceived(job_id)) return;  // not a stream open here
  try {
    const auto job = store_.GetJob(job_id);
    // RECEIVING: still its own; QUEUED and later: its own close got there first.
    if (job && job->state != JobState::kCancelled && job->state != JobState::kFailed) return;
    const bool cancelled = job && job->state == JobState::kCancelled;
    if (estimator_->EndOpen(job_id,
                            cancelled ? StreamEnd::kCancelled : StreamEnd::kEndedElsewhere)) {
      spdlog::info("job {}: {} elsewhere; its stream here ends", job_id,
                   cancelled ? "cancelled" : "ended");
    }
  } catch (const std::exception& e) {
    spdlog::warn("job {}: reading the state of its open stream failed: {}", job_id, e.what());
  }
}

void NoiseAnalysisServiceImpl::EndOpenStreams() {
  estimator_->EndAllOpen(StreamEnd::kServerStopping);
}

int NoiseAnalysisServiceImpl::ExpireUploads() {
  auto now_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                    std::chrono::system_clock::now().time_since_epoch())
                    .count();
  int expired = 0;
  for (const UploadRecord& u : store_.ListUploads()) {
    if (u.job_id != 0 || now_ms - u.create_ms < options_.upload_ttl_s * 1000) continue;
    std::error_code ec;
    fs::remove(u.spool_path, ec);
    store_.DeleteUpload(u.upload_id);
    ++expired;
  }
  if (expired)
    spdlog::info("expired {} upload(s) unfinished after {} s", expired, options_.upload_ttl_s);
  return expired;
}

v1::Job NoiseAnalysisServiceImpl::ToProto(const JobRecord& job) {
  v1::Job j = JobToProto(job);
  // While its stream is open here (also once CancelJob has ended its job, until the call
  // notices) the count in memory is the true one; the store has the frames on disk.
  if (auto frames = estimator_->FramesReceived(job.id)) j.set_frames_received(*frames);
  for (auto& e : estimator_->Get(job.id)) *j.add_running_estimates() = std::move(e);
  return j;
}

Status NoiseAnalysisServiceImpl::Visible(const grpc::CallbackServerContext& ctx,
                                         const std::string& name, JobRecord* job, Role need) {
  Identity id = Caller(ctx);
  if (Status st = RequireRole(id, need); !st.ok()) return st;
  int64_t job_id = ParseJobName(name);
  if (job_id == 0) {
    return {StatusCode::INVALID_ARGUMENT, "job name must be 'jobs/{id}', got '" + name + "'"};
  }
  std::optional<JobRecord> found;
  try {
    found = store_.GetJob(job_id);
  } catch (const StoreError& e) {  // reactors call this outside Answer
    return StoreStatus(e);
  }
  if (!found || (id.authenticated && !id.admin && found->room != id.room)) {
    return {StatusCode::NOT_FOUND, name + " does not exist"};
  }
  *job = std::move(*found);
  return Status::OK;
}

grpc::ServerReadReactor<v1::UploadRecordingRequest>* NoiseAnalysisServiceImpl::UploadRecording(
    grpc::CallbackServerContext* ctx, v1::Job* response) {
  return NewUploadReactor(*this, ctx, response);
}

grpc::ServerReadReactor<v1::StreamSamplesRequest>* NoiseAnalysisServiceImpl::StreamSamples(
    grpc::CallbackServerContext* ctx, v1::Job* response) {
  return NewStreamReactor(*this, ctx, response);
}

grpc::ServerWriteReactor<v1::JobEvent>* NoiseAnalysisServiceImpl::WatchJob(
    grpc::CallbackServerContext* ctx, const v1::WatchJobRequest* request) {
  return NewWatchReactor(*this, ctx, request->name());
}

grpc::ServerUnaryReactor* NoiseAnalysisServiceImpl::WaitJob(grpc::CallbackServerContext* ctx,
                                                            const v1::WaitJobRequest* request,
                                                            v1::Job* response) {
  return NewWaitReactor(*this, ctx, *request, response);
}

grpc::ServerUnaryReactor* NoiseAnalysisServiceImpl::GetUpload(grpc::CallbackServerContext* ctx,
                                                              const v1::GetUploadRequest* request,
                                                              v1::Upload* response) {
  return Answer(ctx, [&]() -> Status {
    Identity id = Caller(*ctx);
    if (Status st = RequireRole(id, Role::kSubmit); !st.ok()) return st;
    std::string room;
    if (Status st = RoomFor(id, request->room(), &room); !st.ok()) return st;
    auto up = store_.GetUpload(UploadKey(room, request->upload_id()));
    if (!up) {
      return {StatusCode::NOT_FOUND, "uploads/" + request->upload_id() + " does not exist"};
    } else {
      response->set_upload_id(request->upload_id());
      response->set_room(up->room);
      if (up->job_id != 0) {
        response->set_job(JobName(up->job_id));
        if (auto job = store_.GetJob(up->job_id)) response->set_committed_bytes(job->size_bytes);
      } else {
        std::error_code ec;
        auto size = fs::file_size(up->spool_path, ec);
        response->set_committed_bytes(ec ? 0 : size);
      }
      return Status::OK;
    }
  });
}

grpc::ServerUnaryReactor* NoiseAnalysisServiceImpl::GetJob(grpc::CallbackServerContext* ctx,
                                                           const v1::GetJobRequest* request,
                                                           v1::Job* response) {
  return Answer(ctx, [&]() -> Status {
    JobRecord job;
    Status st = Visible(*ctx, request->name(), &job);
    if (st.ok()) *response = ToProto(job);
    return st;
  });
}

grpc::ServerUnaryReactor* NoiseAnalysisServiceImpl::ListJobs(grpc::CallbackServerContext* ctx,
                                                             const v1::ListJobsRequest* request,
                                                             v1::ListJobsResponse* response) {
  return Answer(ctx, [&]() -> Status {
    Identity id = Caller(*ctx);
    if (Status st = RequireRole(id, Role::kRead); !st.ok()) return st;
    JobFilter f;
    // Empty: every room the caller may see (its own, or all for admin and without auth).
    if (!request->room().empty() || (id.authenticated && !id.admin)) {
      if (Status st = RoomFor(id, request->room(), &f.room); !st.ok()) return st;
    }
    if (request->state() != v1::JOB_STATE_UNSPECIFIED) {
      if (!v1::JobState_IsValid(request->state())) {
        return {StatusCode::INVALID_ARGUMENT, "unknown state value"};
      }
      f.state = ParseJobState(api::JobStateName(request->state()));
    }
    if (!request->label().empty()) {
      auto eq = request->label().find('=');
      if (eq == std::string::npos || eq == 0) {
        return {StatusCode::INVALID_ARGUMENT, "label filter must be key=value"};
      }
      f.label_key = request->label().substr(0, eq);
      f.label_value = request->label().substr(eq + 1);
    }
    if (request->page_size() < 0) {
      return {StatusCode::INVALID_ARGUMENT,
              "page_size must be 0 (50) to 1000, got " + std::to_string(request->page_size())};
    }
    int size = request->page_size() == 0 ? 50 : std::min(request->page_size(), 1000);
    int64_t before = 0;
    if (!request->page_token().empty()) {
      char* end = nullptr;
      errno = 0;
      before = std::strtoll(request->page_token().c_str(), &end, 10);
      if (!end || *end != '\0' || before <= 0 || errno == ERANGE) {
        return {StatusCode::INVALID_ARGUMENT, "page_token is not one this server returned"};
      }
    }
    auto jobs = store_.ListJobs(f, before, size + 1);
    for (int i = 0; i < std::min<int>(size, jobs.size()); ++i)
      *response->add_jobs() = ToProto(jobs[i]);
    if (static_cast<int>(jobs.size()) > size) {
      response->set_next_page_token(std::to_string(jobs[size - 1].id));
    }
    return Status::OK;
  });
}

grpc::ServerUnaryReactor* NoiseAnalysisServiceImpl::CancelJob(grpc::CallbackServerContext* ctx,
                                                              const v1::CancelJobRequest* request,
                                                              v1::Job* response) {
  return Answer(ctx, [&]() -> Status {
    JobRecord job;
    Status st = Visible(*ctx, request->name(), &job, Role::kSubmit);
    if (st.ok()) {
      auto updated = store_.RequestCancel(job.id, "requested with CancelJob");
      pool_.Cancel(job.id);
      const auto kept = estimator_->EndOpen(job.id, StreamEnd::kCancelled);
      events_.Publish(job.id);
      spdlog::info("job {} room={}: cancel requested", job.id, job.room);
      *response = ToProto(updated ? *updated : job);
      if (kept) response->set_frames_received(*kept);  // as its stream's job keeps them
    }
    return st;
  });
}

grpc::ServerUnaryReactor* NoiseAnalysisServiceImpl::GetResult(grpc::CallbackServerContext* ctx,
                                                              const v1::GetResultRequest* request,
                                                              v1::AnalysisResult* response) {
  return Answer(ctx, [&]() -> Status {
    JobRecord job;
    Status st = Visible(*ctx, request->name(), &job);
    if (st.ok()) {
      if (job.state != JobState::kSucceeded) {
        std::string why = job.state == JobState::kFailed ? " (" + job.error_message + ")" : "";
        st = {StatusCode::FAILED_PRECONDITION, request->name() + " is " + JobStateName(job.state) +
                                                   why + "; a result exists once it SUCCEEDED"};
      } else if (auto json = store_.GetResult(job.id)) {
        *response = ResultToProto(job.id, *json);
        if (job.check) CheckToProto(*job.check, response->mutable_check());
      } else {
        st = {StatusCode::INTERNAL, "the result of " + request->name() + " is missing"};
      }
    }
    return st;
  });
}

grpc::ServerUnaryReactor* NoiseAnalysisServiceImpl::GetServerStatus(
    grpc::CallbackServerContext* ctx, const v1::GetServerStatusRequest*,
    v1::ServerStatus* response) {
  return Answer(ctx, [&]() -> Status {
    Identity id = Caller(*ctx);
    if (Status st = RequireRole(id, Role::kRead); !st.ok()) return st;
    response->set_version(options_.version);
    auto up = std::chrono::steady_clock::now() - started_;
    auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(up).count();
    response->mutable_uptime()->set_seconds(ms / 1000);
    response->mutable_uptime()->set_nanos(static_cast<int32_t>(ms % 1000) * 1000000);
    // A room's token sees its room's jobs only.
    auto counts = store_.CountByState(id.authenticated && !id.admin ? id.room : "");
    response->set_queue_depth(Count(counts, JobStateName(JobState::kQueued)));
    response->set_workers(pool_.size());
    response->set_workers_busy(pool_.busy());
    for (const auto& [k, v] : counts) (*response->mutable_jobs_by_state())[k] = v;
    return Status::OK;
  });
}

}  // namespace mocapnoise::server
