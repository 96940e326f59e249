#include "mocapnoise/recording.h"

namespace mocapnoise {

const char* RecordingFormatName(RecordingFormat format) {
  switch (format) {
    case RecordingFormat::kC3d:
      return "c3d";
    case RecordingFormat::kCsv:
      return "csv";
    case RecordingFormat::kTrc:
      return "trc";
    case RecordingFormat::kSeries:
      return "series";
    case RecordingFormat::kFrames:
      return "frames";
    case RecordingFormat::kStream:
      return "stream";
    case RecordingFormat::kSimulated:
      return "simulated";
  }
  return "unknown";  // not reached: the switch names every enumerator (-Wswitch)
}

}  // namespace mocapnoise
