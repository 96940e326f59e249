#include "mocapnoise/api/recording_format.h"

#include <cmath>
#include <string>

#include "mocapnoise/api/spec.h"
#include "mocapnoise/error.h"
#include "mocapnoise/report/spec_args.h"

namespace mocapnoise::api {

v1::RecordingFormat FormatToProto(Format format) {
  switch (format) {
    case Format::kAuto:
      return v1::RECORDING_FORMAT_AUTO;
    case Format::kC3d:
      return v1::RECORDING_FORMAT_C3D;
    case Format::kCsv:
      return v1::RECORDING_FORMAT_CSV;
    case Format::kTrc:
      return v1::RECORDING_FORMAT_TRC;
    case Format::kSeries:
      return v1::RECORDING_FORMAT_SERIES;
  }
  return v1::RECORDING_FORMAT_UNSPECIFIED;
}

Format FormatFromProto(v1::RecordingFormat format) {
  switch (format) {
    case v1::RECORDING_FORMAT_AUTO:
      return Format::kAuto;
    case v1::RECORDING_FORMAT_C3D:
      return Format::kC3d;
    case v1::RECORDING_FORMAT_CSV:
      return Format::kCsv;
    case v1::RECORDING_FORMAT_TRC:
      return Format::kTrc;
    case v1::RECORDING_FORMAT_SERIES:
      return Format::kSeries;
    case v1::RECORDING_FORMAT_FRAMES:
      throw SpecError(
          "RECORDING_FORMAT_FRAMES is what StreamSamples stores; upload files as AUTO, C3D, CSV, "
          "TRC or SERIES");
    case v1::RECORDING_FORMAT_UNSPECIFIED:
      throw SpecError("format is required: RECORDING_FORMAT_AUTO, _C3D, _CSV, _TRC or _SERIES");
    default:
      throw SpecError("unknown format value " + std::to_string(format) +
                      " (use AUTO, C3D, CSV, TRC or SERIES)");
  }
}

ReadOptions ReadOptionsFromProto(v1::RecordingFormat format, const v1::AnalysisSpec& spec) {
  ReadOptions o;
  o.format = FormatFromProto(format);
  if (spec.has_rate_hz()) {
    if (!(spec.rate_hz() > 0) || !std::isfinite(spec.rate_hz())) {
      throw SpecError("spec.rate_hz must be a positive number of Hz");
    }
    o.rate_hz = spec.rate_hz();
  }
  report::ApplyReadArgs(SpecArgsFromProto(spec), o);
  return o;
}

}  // namespace mocapnoise::api
