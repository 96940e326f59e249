#include "web/web_upload.h"

#include <nlohmann/json.hpp>

#include "call_support.h"
#include "mocapnoise/api/digest.h"
#include "mocapnoise/api/job_state.h"
#include "mocapnoise/api/spec.h"
#include "mocapnoise/error.h"
#include "web/web_session.h"

namespace mocapnoise::server::web {

namespace {
constexpr size_t kChunkBytes = size_t{1} << 20;  // UploadChunk's limit
}

UploadForwarder::UploadForwarder(const std::shared_ptr<grpc::Channel>& service)
    : stub_(v1::NoiseAnalysisService::NewStub(service)) {}

Reply UploadForwarder::Upload(const UploadRequest& r, const BodyReader& body) {
  // Checked here so the refusal names the query parameters, not the gRPC header's fields. The
  // body is streamed to the service as it arrives, so no id can be derived from its SHA-256
  // before the header is sent: request_id is required (the page sends the SHA-256 of the file
  // and its options, README "The web interface").
  if (!ValidId(r.request_id)) {
    return ErrorReply(400,
                      "the query parameter request_id is required: 1-128 characters of "
                      "[A-Za-z0-9_-] (a UUID, or the file's SHA-256 in hex); the same id with "
                      "the same file and options is the same job");
  }
  if (r.file_name.empty() || r.file_name.size() > 255) {
    return ErrorReply(400, "the query parameter file_name must be 1-255 characters");
  }
  report::SpecArgs args;
  if (!r.fit.empty()) args.fit = r.fit;
  v1::UploadRecordingRequest header;
  try {
    *header.mutable_header()->mutable_spec() = api::SpecToProto(args, std::nullopt);
  } catch (const Error& e) {
    return ErrorReply(400, e.what());
  }
  v1::UploadHeader& h = *header.mutable_header();
  h.set_upload_id(RandomToken().substr(0, 32));
  h.set_request_id(r.request_id);
  h.set_room(r.room);
  h.set_file_name(r.file_name);
  h.set_format(v1::RECORDING_FORMAT_AUTO);
  h.set_expected_size_bytes(r.size_bytes);
  for (const auto& [k, v] : r.labels) (*h.mutable_labels())[k] = v;

  grpc::ClientContext ctx;
  if (!r.token.empty()) ctx.AddMetadata("authorization", "Bearer " + r.token);
  v1::Job job;
  std::unique_ptr<grpc::ClientWriter<v1::UploadRecordingRequest>> writer =
      stub_->UploadRecording(&ctx, &job);
  bool open = writer->Write(header);
  api::Sha256 sha;
  uint64_t sent = 0;
  std::string pending;
  v1::UploadRecordingRequest chunk;
  auto send = [&](size_t n) {
    chunk.mutable_chunk()->set_offset_bytes(sent);
    chunk.mutable_chunk()->set_data(pending.substr(0, n));
    pending.erase(0, n);
    sent += n;
    open = open && writer->Write(chunk);
  };
  const bool complete = open && body([&](const char* data, size_t n) {
                          sha.Update(data, n);
                          pending.append(data, n);
                          while (open && pending.size() >= kChunkBytes) send(kChunkBytes);
                          return open;  // the service refused: stop reading
                        });
  if (open && complete) {
    if (!pending.empty()) send(pending.size());
    v1::UploadRecordingRequest trailer;
    trailer.mutable_trailer()->set_total_size_bytes(sent);
    trailer.mutable_trailer()->set_sha256_hex(sha.HexDigest());
    open = open && writer->Write(trailer);
  }
  writer->WritesDone();
  const grpc::Status st = writer->Finish();
  if (!st.ok()) return FromStatus(st);
  if (!complete) return ErrorReply(400, "the upload's body ended early");
  return Reply{
      200, nlohmann::json{{"name", job.name()}, {"state", api::JobStateName(job.state())}}.dump()};
}

}  // namespace mocapnoise::server::web
