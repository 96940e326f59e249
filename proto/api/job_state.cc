#include "mocapnoise/api/job_state.h"

#include <string_view>

namespace mocapnoise::api {

namespace {
constexpr std::string_view kPrefix = "JOB_STATE_";
}

std::string JobStateName(v1::JobState state) {
  std::string n = v1::JobState_Name(state);
  return std::string_view(n).starts_with(kPrefix) ? n.substr(kPrefix.size()) : n;
}

std::optional<v1::JobState> JobStateFromName(const std::string& name) {
  v1::JobState s;
  if (!v1::JobState_Parse(std::string(kPrefix) + name, &s)) return std::nullopt;
  return s;
}

bool IsFinal(v1::JobState s) {
  return s == v1::JOB_STATE_SUCCEEDED || s == v1::JOB_STATE_FAILED || s == v1::JOB_STATE_CANCELLED;
}

}  // namespace mocapnoise::api
