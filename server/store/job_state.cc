#include "store/job_store.h"

namespace mocapnoise::server {

const char* JobStateName(JobState s) {
  switch (s) {
    case JobState::kReceiving:
      return "RECEIVING";
    case JobState::kQueued:
      return "QUEUED";
    case JobState::kRunning:
      return "RUNNING";
    case JobState::kSucceeded:
      return "SUCCEEDED";
    case JobState::kFailed:
      return "FAILED";
    case JobState::kCancelled:
      return "CANCELLED";
  }
  return "UNKNOWN";
}

std::optional<JobState> ParseJobState(const std::string& name) {
  for (JobState s : {JobState::kReceiving, JobState::kQueued, JobState::kRunning,
                     JobState::kSucceeded, JobState::kFailed, JobState::kCancelled}) {
    if (name == JobStateName(s)) return s;
  }
  return std::nullopt;
}

std::string CancelledStage(const std::string& reason) {
  return reason.empty() ? "cancelled" : "cancelled: " + reason;
}

}  // namespace mocapnoise::server
