// C3D reader (Intel, DEC and MIPS processors; int16 and float storage; LABELS2... and long
// trials). Format facts: c3d_format.h.

#include "io/c3d_reader.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <string>

#include "io/c3d_bytes.h"
#include "io/c3d_decode.h"
#include "io/c3d_deferred.h"
#include "io/c3d_format.h"
#include "io/c3d_parameters.h"
#include "io/c3d_units.h"
#include "mocapnoise/channels.h"
#include "mocapnoise/error.h"
#include "mocapnoise/io.h"
#include "util/format.h"

namespace mocapnoise {
namespace {

std::string Hex(uint8_t byte) {
  char text[8];
  std::snprintf(text, sizeof text, "0x%02x", byte);
  return text;
}

using namespace c3d;

std::string Fmt(double v) { return util::FormatNumber("%.6g", v); }

void MakeLabelsUnique(std::vector<MarkerTrack>& markers, std::vector<std::string>* warnings) {
  std::map<std::string, int> seen;
  for (size_t i = 0; i < markers.size(); ++i) {
    std::string& label = markers[i].label;
    if (label.empty()) {
      // std::string(1, 'P'), not "P": GCC 12 warns -Wrestrict (falsely) on the literal.
      label = std::string(1, 'P') + std::to_string(i + 1);
      warnings->push_back("point " + std::to_string(i) + " has a blank label; named " + label);
    }
    int& count = seen[label];
    if (++count > 1) {
      std::string unique = label + "#" + std::to_string(count);
      warnings->push_back("duplicate label " + label + " at point " + std::to_string(i) +
                          "; named " + unique);
      label = unique;
    }
  }
}

C3dProcessor ProcessorFromCode(int code, const std::string& name, uint64_t offset) {
  switch (code) {
    case kProcessorIntel:
    case kProcessorTypeIntel:
      return C3dProcessor::kIntel;
    case kProcessorDec:
    case kProcessorTypeDec:
      return C3dProcessor::kDec;
    case kProcessorMips:
    case kProcessorTypeMips:
      return C3dProcessor::kMips;
    default:
      throw InputError(name, FilePosition::Byte(offset),
                       "processor type 84 (Intel), 85 (DEC) or 86 (MIPS)", std::to_string(code));
  }
}

// Reads one file in the order the checks must happen: each step may warn or throw, and each
// uses what the earlier ones settled.
class C3dReader {
 public:
  // With `owner` (keeping `bytes` alive) and options.defer_axes, the axes stay in the file.
  C3dReader(std::span<const uint8_t> bytes, const std::string& name, const ReadOptions& options,
            const std::function<void(uint64_t, uint64_t)>& done_with,
            std::shared_ptr<const void> owner)
      : name_(name),
        options_(options),
        done_with_(done_with),
        owner_(options.defer_axes ? std::move(owner) : nullptr),
        b_(bytes, name_),
        params_(b_) {
    rec_.path = name;
    rec_.format = RecordingFormat::kC3d;
  }

  Recording Read() {
    OpenParameterSection();
    ReadHeaderWords();
    ChoosePointCount();
    ChooseScale();
    ChooseDataStart();
    ChooseRate();
    ChooseFrames();
    ReadAnalogInfo();
    NameMarkers();
    DecodeFrames();
    rec_.c3d = info_;
    std::vector<std::string> file_labels;
    if (owner_) {
      for (const MarkerTrack& m : rec_.markers) file_labels.push_back(m.label);
    }
    ApplyPointUnits(params_, options_, scale_, rec_);
    if (owner_) Defer(file_labels);
    return std::move(rec_);
  }

 private:
  // The header block, the processor and the parameter records.
  void OpenParameterSection() {
    b_.Need(0, kBlockBytes, "a 512-byte C3D header block");
    int param_block = b_.U8(header::kParameterBlock);
    if (b_.U8(header::kKey) != kKeyByte) {
      throw InputError(name_, FilePosition::Byte(header::kKey), "the C3D key byte 0x50 ('P')",
                       Hex(b_.U8(header::kKey)) + " (not a C3D file?)");
    }
    if (param_block < 2) {
      throw InputError(name_, FilePosition::Byte(header::kParameterBlock),
                       "a parameter-section block number >= 2", std::to_string(param_block));
    }
    info_.parameter_block = param_block;
    param_start_ = (param_block - 1) * kBlockBytes;
    b_.Need(param_start_, parameter_section::kFirstRecord,
            "the parameter section header (header byte 0 points to block " +
                std::to_string(param_block) + ")");
    const uint64_t proc_at = param_start_ + parameter_section::kProcessor;
    info_.processor = ProcessorFromCode(b_.U8(proc_at), name_, proc_at);
    b_.set_processor(info_.processor);
    int param_blocks = b_.U8(param_start_ + parameter_section::kBlockCount);
    uint64_t param_end = param_start_ + uint64_t(param_blocks) * kBlockBytes;
    if (param_blocks == 0 || param_end > b_.size()) {
      rec_.warnings.push_back("parameter section size (" + std::to_string(param_blocks) +
                              " blocks) does not fit the file; reading to the end of the file");
      param_end = b_.size();
    }
    records_end_ = params_.Parse(param_start_, param_end, &rec_.warnings);
  }

  // Header words, decoded now that the processor is known.
  void ReadHeaderWords() {
    header_points_ = b_.U16(header::kPoints);
    analog_total_ = b_.U16(header::kAnalogTotal);
    info_.header_first_frame = b_.U16(header::kFirstFrame);
    info_.header_last_frame = b_.U16(header::kLastFrame);
    info_.header_scale = b_.F32(header::kScale);
    info_.data_start_block = b_.U16(header::kDataStart);
    info_.analog_samples_per_frame = b_.U16(header::kAnalogPerFrame);
    header_rate_ = b_.F32(header::kRate);
  }

  void ChoosePointCount() {
    points_ = header_points_;
    if (auto used = params_.Number("POINT:USED")) {
      if (uint32_t(*used) != header_points_) {
        rec_.warnings.push_back("POINT:USED " + Fmt(*used) + " differs from header word 2 (" +
                                std::to_string(header_points_) + "); using POINT:USED");
      }
      points_ = uint32_t(*used);
    }
    if (points_ == 0) {
      throw InputError(name_, FilePosition::Byte(header::kPoints),
                       "at least one 3D point per frame", "0 points");
    }
  }

  // Storage follows the sign of the header scale; int16 coordinates use |POINT:SCALE|.
  void ChooseScale() {
    if (!std::isfinite(info_.header_scale) || info_.header_scale == 0) {
      throw InputError(name_, FilePosition::Byte(header::kScale),
                       "a nonzero finite 3D scale factor (its sign selects int16 or float storage)",
                       Fmt(info_.header_scale));
    }
    info_.storage = info_.header_scale < 0 ? C3dStorage::kFloat : C3dStorage::kInt16;
    scale_ = std::abs(info_.header_scale);
    info_.point_scale = info_.header_scale;
    if (auto ps = params_.Number("POINT:SCALE", 0, false)) {
      info_.point_scale = *ps;
      if (std::isfinite(*ps) && *ps != 0) {
        if (std::abs(std::abs(*ps) - scale_) > 1e-6 * scale_) {
          rec_.warnings.push_back(
              "scale mismatch: header scale " + Fmt(info_.header_scale) +
              " differs from POINT:SCALE " + Fmt(*ps) +
              "; coordinates use |POINT:SCALE|, storage follows the header sign");
        }
        scale_ = std::abs(*ps);
      }
    }
  }

  void ChooseDataStart() {
    if (auto ds = params_.Number("POINT:DATA_START")) {
      if (int(*ds) != info_.data_start_block) {
        rec_.warnings.push_back("POINT:DATA_START " + Fmt(*ds) + " differs from header word 9 (" +
                                std::to_string(info_.data_start_block) + "); using the header");
      }
    }
    if (info_.data_start_block < 2) {
      throw InputError(name_, FilePosition::Byte(header::kDataStart),
                       "a data-section block number >= 2", std::to_string(info_.data_start_block));
    }
    data_start_ = (uint64_t(info_.data_start_block) - 1) * kBlockBytes;
    if (data_start_ > param_start_ && data_start_ < records_end_) {
      // The parameter records run into the data section: the chain or the header is corrupt.
      throw InputError(name_, FilePosition::Byte(header::kDataStart),
                       "a data section that starts after the last parameter record (byte " +
                           std::to_string(records_end_) + ")",
                       "data start block " + std::to_string(info_.data_start_block) + " (byte " +
                           std::to_string(data_start_) + ")");
    }
    if (data_start_ > b_.size()) {
      throw InputError(name_, FilePosition::Byte(header::kDataStart),
                       "a data start block inside the file",
                       "block " + std::to_string(info_.data_start_block) + " (byte " +
                           std::to_string(data_start_) + ") past the end (" +
                           std::to_string(b_.size()) + " bytes)");
    }
  }

  void ChooseRate() {
    double rate = header_rate_;
    if (auto r = params_.Number("POINT:RATE", 0, false)) rate = *r;
    if (options_.rate_hz) rate = *options_.rate_hz;
    if (!std::isfinite(rate) || rate <= 0) {
      throw InputError(name_, FilePosition::Byte(header::kRate),
                       "a positive 3D frame rate (POINT:RATE)", Fmt(rate));
    }
    rec_.rate_hz = rate;
  }

  // Frame count (docs/c3d-format.md §6): POINT:FRAMES by its type, TRIAL words past 65535; never
  // more than the file holds.
  void ChooseFrames() {
    uint64_t frames = info_.header_last_frame >= info_.header_first_frame
                          ? uint64_t(info_.header_last_frame) - info_.header_first_frame + 1
                          : 0;
    uint64_t first_number = info_.header_first_frame;
    if (auto f = params_.Number("POINT:FRAMES")) frames = uint64_t(std::max(0.0, *f));
    if (frames == kLongTrialFrames || info_.header_last_frame == kLongTrialFrames) {
      auto s0 = params_.Number("TRIAL:ACTUAL_START_FIELD", 0),
           s1 = params_.Number("TRIAL:ACTUAL_START_FIELD", 1);
      auto e0 = params_.Number("TRIAL:ACTUAL_END_FIELD", 0),
           e1 = params_.Number("TRIAL:ACTUAL_END_FIELD", 1);
      if (s0 && s1 && e0 && e1) {
        uint64_t start = uint64_t(*s0) + (uint64_t(*s1) << 16);
        uint64_t stop = uint64_t(*e0) + (uint64_t(*e1) << 16);
        if (stop >= start) {
          frames = stop - start + 1;
          first_number = start;
        }
      } else if (auto lf = params_.Number("POINT:LONG_FRAMES", 0, false)) {
        frames = uint64_t(std::max(0.0, *lf));
      }
    }
    word_ = info_.storage == C3dStorage::kFloat ? 4 : 2;
    frame_bytes_ = uint64_t(points_) * 4 * word_ + uint64_t(analog_total_) * word_;
    const uint64_t fit = (b_.size() - data_start_) / frame_bytes_;
    if (frames > fit) {
      rec_.warnings.push_back("file holds " + std::to_string(fit) +
                              " complete frames but declares " + std::to_string(frames) +
                              "; reading " + std::to_string(fit));
      frames = fit;
    }
    if (frames > options_.max_frames) {
      throw InputError(name_, FilePosition::None(),
                       "at most " + std::to_string(options_.max_frames) + " frames",
                       std::to_string(frames) + " frames");
    }
    if (frames == 0) {
      throw InputError(name_, FilePosition::Byte(data_start_),
                       "at least one complete frame of data", "none");
    }
    rec_.frames = frames;
    rec_.first_frame_number = first_number;
  }

  void ReadAnalogInfo() {
    if (auto au = params_.Number("ANALOG:USED")) info_.analog_channels = int(*au);
    if (auto ar = params_.Number("ANALOG:RATE", 0, false)) info_.analog_rate_hz = *ar;
    if (info_.analog_channels == 0 && analog_total_ > 0 && info_.analog_samples_per_frame > 0) {
      info_.analog_channels = int(analog_total_ / info_.analog_samples_per_frame);
    }
    if (info_.analog_channels == 0) info_.analog_rate_hz = 0;
  }

  // Labels (POINT:LABELS, then LABELS2, LABELS3...) and the sized marker tracks (the units:
  // c3d_units.h).
  void NameMarkers() {
    std::vector<std::string> labels = params_.Strings("POINT:LABELS");
    for (int k = 2; labels.size() < points_; ++k) {
      std::vector<std::string> more = params_.Strings("POINT:LABELS" + std::to_string(k));
      if (more.empty()) break;
      labels.insert(labels.end(), more.begin(), more.end());
    }
    if (labels.size() < points_) {
      rec_.warnings.push_back("POINT:LABELS names " + std::to_string(labels.size()) + " of " +
                              std::to_string(points_) + " points; the rest are named P<n>");
    }
    rec_.markers.resize(points_);
    for (uint32_t p = 0; p < points_; ++p) {
      rec_.markers[p].label = p < labels.size() ? labels[p] : std::string();
    }
    MakeLabelsUnique(rec_.markers, &rec_.warnings);
  }

  // The points of every frame (c3d_decode.h), only the axes options_.channels needs; the
  // frames decoded so far go to options_.on_frames whenever the decoder is done with a range.
  void DecodeFrames() {
    std::vector<std::string> labels;
    for (const MarkerTrack& m : rec_.markers) labels.push_back(m.label);
    const std::vector<uint8_t> want = AxesNeeded(labels, options_.channels);
    // One axis is stored as cheaply as it is decoded later: only more are worth deferring.
    int axes = 0;
    for (uint8_t w : want) axes += std::popcount(unsigned(w));
    // A caller of on_frames is handed the decoded axes: nothing to defer.
    if (axes <= 1 || options_.on_frames) owner_ = nullptr;
    layout_ = FrameLayout{info_.processor, info_.storage,    data_start_, frame_bytes_,
                          rec_.frames,     points_,          scale_,      options_.residuals,
                          rec_.rate_hz,    owner_ == nullptr};
    // Runs whose tracks are emptied after each call reuse one run's memory: small runs touch
    // (and have the kernel zero) less of it, for ~4 TLB flushes per MB of frames.
    if (options_.on_frames && !options_.keep_frames) layout_.done_bytes = uint64_t{1} << 20;
    const FrameLayout& layout = layout_;
    FrameRun run;
    run.rate_hz = rec_.rate_hz;
    run.recording_frames = rec_.frames;
    if (info_.storage == C3dStorage::kInt16) {  // as ApplyPointUnits sets the recording's
      run.resolution = scale_;
      run.resolution_stated = true;
    }
    if (options_.on_frames) {
      const std::vector<bool> kept = KeptMarkers(params_, options_, rec_.markers);
      for (size_t p = 0; p < kept.size(); ++p) {
        if (kept[p]) run.markers.push_back(&rec_.markers[p]);
      }
    }
    const std::function<void(uint64_t, uint64_t)> done_and_run = [&](uint64_t at, uint64_t n) {
      if (done_with_) done_with_(at, n);
      const uint64_t decoded = (at + n - data_start_) / frame_bytes_;
      run.first += run.count;
      run.count = decoded - run.first;
      if (run.count > 0 && !run.markers.empty()) options_.on_frames(run);
      if (options_.keep_frames) return;
      // The next run is appended into the same (reserved, already touched) memory.
      run.stored_first = decoded;
      for (MarkerTrack& m : rec_.markers) {
        m.x.clear();
        m.y.clear();
        m.z.clear();
        m.residual.clear();
        m.flags.clear();
      }
    };
    const DecodeCounts counts = DecodePoints(b_.bytes(), layout, want, rec_.markers,
                                             options_.on_frames ? done_and_run : done_with_);
    info_.modelled_samples = counts.modelled;
    info_.invalid_samples = counts.invalid;
  }

  // The kept markers (after ApplyPointUnits) decoded from the file through their point index.
  void Defer(const std::vector<std::string>& file_labels) {
    std::vector<uint32_t> points;
    for (const MarkerTrack& m : rec_.markers) {
      // Labels are unique (MakeLabelsUnique) and the kept markers keep file order.
      const auto at = std::find(file_labels.begin(), file_labels.end(), m.label);
      points.push_back(uint32_t(at - file_labels.begin()));
    }
    rec_.deferred = std::make_shared<DeferredC3dAxes>(owner_, b_.bytes(), layout_,
                                                      std::move(points), done_with_);
  }

  const std::string& name_;
  const ReadOptions& options_;
  const std::function<void(uint64_t, uint64_t)>& done_with_;
  std::shared_ptr<const void> owner_;  // set: the axes are deferred
  FrameLayout layout_;
  C3dBytes b_;
  ParameterTable params_;
  Recording rec_;
  C3dInfo info_;

  uint64_t param_start_ = 0;  // byte offset of the parameter section
  uint64_t records_end_ = 0;  // end of the last parameter record
  uint32_t header_points_ = 0;
  uint32_t analog_total_ = 0;  // analog samples per 3D frame, all channels
  double header_rate_ = 0;
  uint32_t points_ = 0;
  double scale_ = 0;          // |scale| applied to int16 coordinates and residuals
  uint64_t data_start_ = 0;   // byte offset of the first frame
  uint64_t word_ = 0;         // bytes per stored number: 2 (int16) or 4 (float)
  uint64_t frame_bytes_ = 0;  // one frame: points and analog samples
};

}  // namespace

Recording ReadC3d(std::span<const uint8_t> bytes, const std::string& name,
                  const ReadOptions& options) {
  return C3dReader(bytes, name, options, {}, nullptr).Read();
}

Recording ReadC3dReleasing(std::span<const uint8_t> bytes, const std::string& name,
                           const ReadOptions& options,
                           const std::function<void(uint64_t, uint64_t)>& done_with,
                           std::shared_ptr<const void> owner) {
  return C3dReader(bytes, name, options, done_with, std::move(owner)).Read();
}

}  // namespace mocapnoise
