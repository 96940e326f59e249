#include "convert.h"

#include <spdlog/spdlog.h>

#include <cctype>
#include <limits>
#include <nlohmann/json.hpp>

#include "mocapnoise/api/digest.h"
#include "mocapnoise/api/recording_format.h"
#include "mocapnoise/api/spec.h"
#include "mocapnoise/api/timestamp.h"
#include "mocapnoise/error.h"
#include "room_baseline.h"

namespace mocapnoise::server {

std::string SerializeMeta(const JobMeta& meta) {
  pb::Job j;
  j.set_file_name(meta.file_name);
  j.set_format(meta.format);
  *j.mutable_spec() = meta.spec;
  *j.mutable_capture_time() = meta.capture_time;
  j.set_frames_received(meta.frames_received);
  j.set_recording_sha256(meta.recording_sha256);
  return j.SerializeAsString();
}

JobMeta ParseMeta(const JobRecord& job) {
  pb::Job j;
  if (!j.ParseFromString(job.meta)) {
    throw CorruptRecord(JobName(job.id) + ": the stored request (meta, " +
                        std::to_string(job.meta.size()) +
                        " bytes) is not a serialized mocapnoise.v1.Job; the job cannot run");
  }
  JobMeta m;
  m.file_name = j.file_name();
  m.format = j.format();
  m.spec = j.spec();
  m.capture_time = j.capture_time();
  m.frames_received = j.frames_received();
  m.recording_sha256 = j.recording_sha256();
  return m;
}

std::string JobName(int64_t id) { return "jobs/" + std::to_string(id); }

int64_t ParseJobName(const std::string& name) {
  constexpr std::string_view kPrefix = "jobs/";
  if (!std::string_view(name).starts_with(kPrefix) || name.size() == kPrefix.size() ||
      name.size() > kPrefix.size() + 18) {
    return 0;
  }
  int64_t id = 0;
  for (size_t i = kPrefix.size(); i < name.size(); ++i) {
    if (name[i] < '0' || name[i] > '9') return 0;
    id = id * 10 + (name[i] - '0');
  }
  return id;
}

pb::JobState StateToProto(JobState s) {
  switch (s) {
    case JobState::kReceiving:
      return pb::JOB_STATE_RECEIVING;
    case JobState::kQueued:
      return pb::JOB_STATE_QUEUED;
    case JobState::kRunning:
      return pb::JOB_STATE_RUNNING;
    case JobState::kSucceeded:
      return pb::JOB_STATE_SUCCEEDED;
    case JobState::kFailed:
      return pb::JOB_STATE_FAILED;
    case JobState::kCancelled:
      return pb::JOB_STATE_CANCELLED;
  }
  return pb::JOB_STATE_UNSPECIFIED;
}

pb::Job JobToProto(const JobRecord& job) {
  pb::Job j;
  if (!j.ParseFromString(job.meta)) {
    // Shown with the store's fields only; the worker fails such a job (ParseMeta).
    spdlog::warn(
        "{}: the stored request (meta, {} bytes) is not a serialized mocapnoise.v1.Job; "
        "showing the job without its file name, format and spec",
        JobName(job.id), job.meta.size());
    j.Clear();
  }
  j.set_name(JobName(job.id));
  j.set_state(StateToProto(job.state));
  j.set_room(job.room);
  j.set_request_id(job.request_id);
  for (const auto& [k, v] : job.labels) (*j.mutable_labels())[k] = v;
  *j.mutable_create_time() = api::TimestampFromUnixMs(job.create_ms);
  if (job.start_ms) *j.mutable_start_time() = api::TimestampFromUnixMs(job.start_ms);
  if (job.end_ms) *j.mutable_end_time() = api::TimestampFromUnixMs(job.end_ms);
  j.set_progress_fraction(job.progress);
  j.set_stage(job.stage);
  j.set_attempt(job.attempt);
  j.set_size_bytes(job.size_bytes);
  j.set_cancel_requested(job.cancel_requested);
  if (job.state == JobState::kFailed) {
    j.mutable_error()->set_code(job.error_code);
    j.mutable_error()->set_message(job.error_message);
  }
  if (job.check) CheckToProto(*job.check, j.mutable_check());
  return j;
}

std::string ValidateSpec(pb::RecordingFormat format, const pb::AnalysisSpec& spec) {
  try {
    api::ReadOptionsFromProto(format, spec);
    report::BuildSpec(api::SpecArgsFromProto(spec));
  } catch (const SpecError& e) {
    return e.what();
  }
  return {};
}

std::string RequestHash(const std::string& kind, const std::string& file_name,
                        pb::RecordingFormat format, const pb::AnalysisSpec& spec,
                        const std::map<std::string, std::string>& labels,
                        const google::protobuf::Timestamp& capture_time, const std::string& extra) {
  // Length-prefixed fields.
  std::string canon;
  auto add = [&](const std::string& s) {
    canon += std::to_string(s.size());
    canon += ':';
    canon += s;
  };
  add(kind);
  add(file_name);
  add(std::to_string(format));
  // The effective words (defaults filled in), so an empty field and its default are the same
  // request.
  report::SpecArgs a = api::SpecArgsFromProto(spec);
  add(a.channels);
  add(a.estimators);
  add(a.taus);
  add(a.data_type);
  add(a.hampel);
  add(std::to_string(a.confidence));
  add(a.psd ? "psd" : "");
  add(a.totdev_bias_correction ? "bias" : "");
  add(a.fit);
  add(a.weights);
  add(a.gm ? std::to_string(*a.gm) : "-");
  add(a.sin ? std::to_string(*a.sin) : "-");
  add(std::to_string(a.bootstrap));
  add(std::to_string(a.seed));
  add(spec.has_rate_hz() ? std::to_string(spec.rate_hz()) : "-");
  add(a.allow_motion ? "motion" : "");
  add(std::to_string(a.static_limit_mm));
  add(a.unit);
  add(a.model_outputs ? "model" : "");
  add(a.resample_hz ? std::to_string(*a.resample_hz) : "-");
  add(std::to_string(a.max_gap_s));
  // Only when given, so the hashes of requests without it stay what they were.
  if (a.alpha) add("alpha=" + std::to_string(*a.alpha));
  if (!a.dynamic.empty()) add("dynamic=" + a.dynamic);
  for (const std::string& b : a.bodies) add("body=" + b);
  // Only when not the default, so the hashes of earlier requests stay what they were.
  if (a.static_limit_mrad != 20.0) add("static_limit_mrad=" + std::to_string(a.static_limit_mrad));
  if (a.body_min_markers != "3") add("body_min_markers=" + a.body_min_markers);
  if (a.edf != "sampled") add("edf=" + a.edf);
  for (const auto& [k, v] : labels) {
    add(k);
    add(v);
  }
  add(capture_time.SerializeAsString());
  add(extra);
  return api::Sha256Hex(canon);
}

pb::AnalysisResult ResultToProto(int64_t job_id, const std::string& analysis_json) {
  pb::AnalysisResult r;
  r.set_job(JobName(job_id));
  r.set_analysis_json(analysis_json);
  auto j = nlohmann::json::parse(analysis_json);
  auto num = [](const nlohmann::json& v) {
    return v.is_number() ? v.get<double>() : std::numeric_limits<double>::quiet_NaN();
  };
  if (j.contains("static_check") && j["static_check"].is_object()) {
    r.set_static_verdict(j["static_check"].value("verdict", ""));
    r.set_max_displacement_mm(
        num(j["static_check"].value("max_displacement_mm", nlohmann::json())));
  }
  for (const auto& ch : j.at("channels")) {
    pb::ChannelResult* c = r.add_channels();
    c->set_status(ch.value("status", "ok"));
    if (ch.contains("reason") && ch["reason"].is_string()) c->set_reason(ch["reason"]);
    c->set_name(ch.value("name", ""));
    c->set_unit(ch.value("unit", ""));
    c->set_samples(ch.value("samples", int64_t{0}));
    c->set_valid(ch.value("valid", int64_t{0}));
    c->set_hampel_replaced(ch.value("hampel_replaced", int64_t{0}));
    for (const auto& [estimator, points] : ch.at("curves").items()) {
      pb::Curve* curve = c->add_curves();
      curve->set_estimator(estimator);
      for (const auto& p : points) {
        pb::DeviationPoint* d = curve->add_points();
        d->set_m(p.value("m", int64_t{0}));
        d->set_tau_s(num(p["tau_s"]));
        d->set_dev(num(p["dev"]));
        d->set_terms(p.value("terms", int64_t{0}));
        d->set_edf(num(p["edf"]));
        d->set_alpha(p.value("alpha", 0));
        d->set_lo(num(p["lo"]));
        d->set_hi(num(p["hi"]));
      }
    }
  }
  return r;
}

std::string SafeExtension(const std::string& file_name) {
  auto dot = file_name.rfind('.');
  if (dot == std::string::npos) return "";
  std::string ext;
  for (char c : file_name.substr(dot)) {
    if (c == '.' || std::isalnum(static_cast<unsigned char>(c))) ext.push_back(std::tolower(c));
  }
  return ext.size() > 8 ? "" : ext;
}

}  // namespace mocapnoise::server
