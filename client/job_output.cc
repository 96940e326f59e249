#include "job_output.h"

#include <cstdio>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "check_output.h"
#include "mocapnoise/api/job_state.h"
#include "mocapnoise/api/timestamp.h"
#include "mocapnoise/report/escape.h"

namespace mocapnoise::cli {

using nlohmann::json;

namespace {

json RunningEstimatesJson(const v1::Job& j) {
  json est = json::array();
  for (const auto& e : j.running_estimates()) {
    est.push_back({{"channel", e.channel()},
                   {"tau_s", std::vector<double>(e.tau_s().begin(), e.tau_s().end())},
                   {"adev", std::vector<double>(e.adev().begin(), e.adev().end())}});
  }
  return est;
}

}  // namespace

json JobJson(const v1::Job& j) {
  json out = {
      {"name", j.name()},
      {"state", api::JobStateName(j.state())},
      {"room", j.room()},
      {"file_name", j.file_name()},
      {"request_id", j.request_id()},
      {"labels", json(std::map<std::string, std::string>(j.labels().begin(), j.labels().end()))},
      {"progress", j.progress_fraction()},
      {"stage", j.stage()},
      {"attempt", j.attempt()},
      {"size_bytes", j.size_bytes()},
      {"create_time", api::IsoUtc(j.create_time())},
      {"start_time", api::IsoUtc(j.start_time())},
      {"end_time", api::IsoUtc(j.end_time())},
      {"cancel_requested", j.cancel_requested()}};
  out["error"] = j.has_error() ? json{{"code", j.error().code()}, {"message", j.error().message()}}
                               : json(nullptr);
  if (j.frames_received()) out["frames_received"] = j.frames_received();
  if (!j.recording_sha256().empty()) out["recording_sha256"] = j.recording_sha256();
  if (!j.running_estimates().empty()) out["running_estimates"] = RunningEstimatesJson(j);
  out["check"] = HasCheck(j.check()) ? CheckJson(j.check()) : json(nullptr);
  return out;
}

void PrintJobLine(const v1::Job& j, std::ostream& out) {
  // Names and messages come from other people's files: escaped before they reach a terminal.
  using report::Escaped;
  out << j.name() << "  " << api::JobStateName(j.state()) << "  room " << Escaped(j.room()) << "  "
      << Escaped(j.file_name());
  if (j.state() == v1::JOB_STATE_RUNNING) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "  %.0f%% ", 100 * j.progress_fraction());
    out << buf << Escaped(j.stage());
  }
  if (j.has_error()) out << "  " << j.error().code() << ": " << Escaped(j.error().message());
  // The check column: "check ok", "check alert: x oadev@1s grew: ..." (the reason when not ok),
  // "check ok (repeat of jobs/12)": a repeat is marked whatever its verdict.
  if (HasCheck(j.check())) {
    out << "  check " << j.check().verdict();
    if (!j.check().repeat_of().empty())
      out << " (repeat of " << Escaped(j.check().repeat_of()) << ")";
    if (j.check().verdict() != "ok" && !j.check().reason().empty()) {
      out << ": " << Escaped(j.check().reason());
    }
  }
  out << "\n";
}

void PrintJob(const v1::Job& j, bool json_out) {
  if (json_out) {
    std::cout << JobJson(j).dump(1, ' ', true) << "\n";
  } else {
    PrintJobLine(j, std::cout);
  }
}

}  // namespace mocapnoise::cli
