#pragma once
// Names of the v1 JobState values as people read and type them: "QUEUED", not
// "JOB_STATE_QUEUED".

#include <optional>
#include <string>
#include <vector>

#include "mocapnoise/v1/noise_analysis_service.pb.h"

namespace mocapnoise::api {

std::string JobStateName(v1::JobState state);
// Every state a job can be in: the enum's values but UNSPECIFIED, in the enum's order (the
// one list of states; metrics and gauges iterate it).
const std::vector<v1::JobState>& JobStates();
// The inverse of JobStateName (upper case); nullopt for a name that is no state.
std::optional<v1::JobState> JobStateFromName(const std::string& name);

// SUCCEEDED, FAILED or CANCELLED: the job will not change again.
bool IsFinal(v1::JobState state);

}  // namespace mocapnoise::api
