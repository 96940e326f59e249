#pragma once
// The v1 RecordingFormat enum and the core's file formats (mocapnoise::Format).

#include "mocapnoise/io.h"
#include "mocapnoise/v1/noise_analysis_service.pb.h"

namespace mocapnoise::api {

v1::RecordingFormat FormatToProto(Format format);

// Throws SpecError for UNSPECIFIED, for FRAMES (a server-side format: no file
// reader takes it) and for values this build does not know.
Format FormatFromProto(v1::RecordingFormat format);

// How to read an uploaded file: its format, and spec.rate_hz when set. Throws
// SpecError as FormatFromProto does, or for a rate that is not a positive number.
ReadOptions ReadOptionsFromProto(v1::RecordingFormat format, const v1::AnalysisSpec& spec);

}  // namespace mocapnoise::api
