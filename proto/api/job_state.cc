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

const std::vector<v1::JobState>& JobStates() {
  static const std::vector<v1::JobState> states = [] {
    std::vector<v1::JobState> out;
    const google::protobuf::EnumDescriptor* d = v1::JobState_descriptor();
    for (int i = 0; i < d->value_count(); ++i) {
      const auto s = static_cast<v1::JobState>(d->value(i)->number());
      if (s != v1::JOB_STATE_UNSPECIFIED) out.push_back(s);
    }
    return out;
  }();
  return states;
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
