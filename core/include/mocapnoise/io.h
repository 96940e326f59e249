#pragma once
// Readers and the C3D writer. Every reader throws InputError (error.h) naming the file, the
// byte offset or line/column, what was expected and what was found. No reader reads past the
// end of its input, sizes an allocation by an unchecked header field, or loops unboundedly.

#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mocapnoise/recording.h"

namespace mocapnoise {

enum class Format { kAuto, kC3d, kCsv, kTrc, kSeries };

std::optional<Format> ParseFormat(std::string_view name);  // "auto", "c3d", "csv", ...
std::string_view FormatName(Format format);

// Frames as a reader finishes them (ReadOptions::on_frames): frames [first, first + count) of
// `markers`, the markers the recording will hold, in its order (labels final), at track
// index f - stored_first (0 unless ReadOptions::keep_frames is false: then the tracks hold
// this run only). `recording_frames` and `rate_hz` are the whole recording's.
struct FrameRun {
  std::vector<const MarkerTrack*> markers;
  double rate_hz = 0;
  uint64_t recording_frames = 0;
  uint64_t first = 0, count = 0;
  uint64_t stored_first = 0;
  // Recording::resolution and resolution_stated as the file gives them (C3D int16: its scale,
  // known before the frames; text: the whole file's, which is read before its one run), so a
  // stream of the frames is analysed with the Hampel floor of the file.
  double resolution = 0;
  bool resolution_stated = false;
};

struct ReadOptions {
  Format format = Format::kAuto;
  // Sample rate for inputs that carry none (plain CSV columns, series). Overrides the
  // file's own rate when given.
  std::optional<double> rate_hz;
  // Unit of the values where the file names none (plain CSV columns, series, a C3D without
  // POINT:UNITS); the file's own unit wins where it has one.
  std::string unit;
  // C3D: include the model outputs (POINT:ANGLES, FORCES, MOMENTS, POWERS, SCALARS) as
  // markers in their own units; by default they are listed in Recording::skipped.
  bool model_outputs = false;
  // Text files with a time column whose intervals are irregular: put the samples on a grid
  // of this rate (time_column.h states the method) instead of refusing the file.
  std::optional<double> resample_hz;
  // With resample_hz: runs of empty grid cells up to this long are bridged; longer ones
  // stay gaps.
  double max_gap_s = 0.05;
  // Upper bound on frames a reader will allocate for; larger files are rejected with an
  // InputError rather than exhausting memory. 2^31 frames x 8 bytes per axis is 16 GiB.
  uint64_t max_frames = uint64_t{1} << 31;
  // The channels the caller will extract (see MarkersNeeded; empty: all). The C3D reader
  // decodes only the markers they need; the others keep their labels and empty tracks.
  std::vector<std::string> channels;
  // C3D: decode the per-sample residuals (MarkerTrack::residual). The analysis does not use
  // them; `analyze` turns them off (15 % of a marker's memory: 4 of its 29 bytes a frame).
  bool residuals = true;
  // C3D read by ReadRecording: store no marker axes, only flags and the static check's
  // figures, and keep the file to decode each channel when it is extracted
  // (Recording::deferred), when the channels need more than one axis (one is stored as
  // cheaply as it is decoded later). Other formats and the in-memory ReadC3d ignore it.
  bool defer_axes = false;
  // Called on the reading thread with runs of frames in order, covering every frame once, so
  // a caller can use frames (send them) while the rest is still being read: C3D calls it as
  // it decodes (every few MB of the data section), the text readers once at the end. Every
  // error about the file's structure is thrown before the first call. The run's pointers are
  // valid during the call only.
  std::function<void(const FrameRun&)> on_frames;
  // With on_frames, C3D: false drops each run's samples after its call (the recording comes
  // back with its markers, counts and warnings but empty tracks), so a caller that only
  // passes frames on does not hold them all (no memory for them, nor page faults).
  bool keep_frames = true;
};

// Reads a whole file, choosing the reader from options.format or, for kAuto, from the
// content (C3D key byte 0x50) and the extension.
Recording ReadRecording(const std::string& path, const ReadOptions& options = {});

// In-memory entry points (also used by the fuzz targets). `name` only labels errors.
Recording ReadC3d(std::span<const uint8_t> bytes, const std::string& name,
                  const ReadOptions& options = {});
Recording ReadCsv(std::string_view text, const std::string& name, const ReadOptions& options = {});
Recording ReadTrc(std::string_view text, const std::string& name, const ReadOptions& options = {});
Recording ReadSeries(std::string_view text, const std::string& name,
                     const ReadOptions& options = {});

struct C3dWriteOptions {
  C3dProcessor processor = C3dProcessor::kIntel;
  C3dStorage storage = C3dStorage::kFloat;
  // Resolution for int16 storage (coordinate = int16 * scale), in Recording::unit. For float
  // storage the header stores -scale. Int16 storage rejects coordinates beyond 32767*scale.
  double scale = 0.01;
};

// Encodes a marker recording as C3D. Writes LABELS2, LABELS3... beyond 255 markers and
// TRIAL:ACTUAL_START_FIELD/ACTUAL_END_FIELD with POINT:FRAMES = 65535 beyond 65535 frames.
// Invalid samples are written with a negative fourth word; residuals are written when present.
std::vector<uint8_t> EncodeC3d(const Recording& recording, const C3dWriteOptions& options = {});
void WriteC3d(const Recording& recording, const std::string& path,
              const C3dWriteOptions& options = {});

// Writes the Vicon Nexus "Trajectories" CSV layout (6 decimals, occlusions as empty cells).
void WriteViconCsv(const Recording& recording, const std::string& path);

}  // namespace mocapnoise
