#pragma once
// The `mocapnoise.study/1` JSON document (README "Comparing camera setups"), written by
// `mocapnoise compare --json`, and study members read from analysis JSON (mocapnoise.analysis/1,
// as `analyze --json` prints it and the server stores it), so a study is built the same from
// fresh analyses and from stored results.

#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mocapnoise/study.h"

namespace mocapnoise::report {

// The member of an analysis document: its channels' `estimator` curves and fitted models.
// Throws SpecError for a document that is not an analysis.
StudyMember StudyMemberFromJson(std::string name, std::map<std::string, std::string> labels,
                                const nlohmann::json& analysis, Estimator estimator);

// `analyses[i]` is the analysis document of input member i (Study::order maps it). Each
// member's curve is copied from its analysis as it stands there, and its coefficients from
// its fit, so the study says exactly what `analyze` said of each member.
nlohmann::json StudyToJson(const Study& study, const StudyOptions& options,
                           const std::vector<nlohmann::json>& analyses);

// What a reader of the study should know about its members, one line each (no prefix): their
// own warnings (a truncated file, a channel Hampel rewrote), a member that is not static,
// members of very different lengths, and channels that do not move at all, whose steps the test
// cannot judge. names[i] and analyses[i] are input member i as the user knows it (a path, or
// a job's file name); `study` is StudyToJson's document.
std::vector<std::string> StudyNotes(const std::vector<std::string>& names,
                                    const std::vector<nlohmann::json>& analyses,
                                    const nlohmann::json& study);

}  // namespace mocapnoise::report
