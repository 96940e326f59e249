// ReadRecording: reads a whole file and hands it to the reader its format names (the
// extension first, then the C3D signature), plus the Format names.

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <memory>

#include "io/c3d_format.h"
#include "io/c3d_reader.h"
#include "io/pose_columns.h"
#include "io/text_util.h"
#include "mocapnoise/error.h"
#include "mocapnoise/io.h"
#include "util/large_buffer.h"
#include "util/mapped_file.h"

namespace mocapnoise {

std::optional<Format> ParseFormat(std::string_view n) {
  if (n == "auto") return Format::kAuto;
  if (n == "c3d") return Format::kC3d;
  if (n == "csv") return Format::kCsv;
  if (n == "trc") return Format::kTrc;
  if (n == "series") return Format::kSeries;
  return std::nullopt;
}

std::string_view FormatName(Format f) {
  switch (f) {
    case Format::kC3d:
      return "c3d";
    case Format::kCsv:
      return "csv";
    case Format::kTrc:
      return "trc";
    case Format::kSeries:
      return "series";
    default:
      return "auto";
  }
}

namespace {

// The C3D signature: header byte 1 is the key byte and byte 0 points at a parameter section
// inside the file whose processor byte holds a processor code (84 Intel, 85 DEC, 86 MIPS). A
// text file whose first word has 'P' second ("SPINE.x") fails the second test.
bool LooksLikeC3d(std::span<const uint8_t> bytes) {
  if (bytes.size() < c3d::kBlockBytes || bytes[c3d::header::kKey] != c3d::kKeyByte ||
      bytes[c3d::header::kParameterBlock] < 1) {
    return false;
  }
  const size_t parameters = (size_t(bytes[c3d::header::kParameterBlock]) - 1) * c3d::kBlockBytes;
  const size_t processor = parameters + c3d::parameter_section::kProcessor;
  return parameters + c3d::parameter_section::kFirstRecord <= bytes.size() &&
         c3d::IsProcessorCode(bytes[processor]);
}

// The extension decides; the C3D signature is only consulted for names without a known one,
// so a CSV whose first column is "SPINE.x" stays a CSV. Anything else is a series.
Format ChooseFormat(const std::string& path, std::span<const uint8_t> bytes) {
  std::string ext;
  if (size_t dot = path.rfind('.'); dot != std::string::npos) {
    ext = io_internal::Lower(std::string_view(path).substr(dot + 1));
  }
  if (ext == "c3d") return Format::kC3d;
  if (ext == "trc") return Format::kTrc;
  if (ext == "csv") return Format::kCsv;
  // A QTM TSV export goes to ReadCsv, which tells it by its first line.
  if (io_internal::LooksLikeQtmTsv(
          std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()))) {
    return Format::kCsv;
  }
  if (LooksLikeC3d(bytes)) return Format::kC3d;
  return Format::kSeries;
}

// What the OS said about a failed call on the file (strerror of errno), for the error text.
std::string OsReason(const char* what) {
  return std::string(what) + " (" + std::strerror(errno) + ")";
}

// The whole file in an uninitialised, huge-page-backed buffer: a zero-filled vector costs a
// memset and a 4 KiB page fault per page before read() overwrites it all (measured: about a
// third of reading a 124 MB C3D). A directory, a missing or unreadable file is an InputError
// with the OS's reason, not a read of whatever size a directory stream reports.
util::LargeBuffer<uint8_t> ReadWholeFile(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(path, FilePosition::None(), "a readable file", OsReason("open"));
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    throw InputError(path, FilePosition::None(), "a readable file", OsReason("stat"));
  }
  if (S_ISDIR(st.st_mode)) {
    throw InputError(path, FilePosition::None(), "a recording file", "a directory");
  }
  if (!S_ISREG(st.st_mode)) {
    throw InputError(path, FilePosition::None(), "a regular file (a recording)",
                     "a device, pipe or socket");
  }
  const auto size = static_cast<size_t>(st.st_size);
  util::LargeBuffer<uint8_t> bytes(size);
  for (size_t at = 0; at < size;) {
    const ssize_t n = ::read(fd, bytes.data() + at, size - at);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw InputError(path, FilePosition::Byte(at), "a readable file", OsReason("read"));
    if (n == 0) {
      throw InputError(path, FilePosition::Byte(at), std::to_string(size) + " bytes",
                       "the end of the file (it shrank while it was read)");
    }
    at += static_cast<size_t>(n);
  }
  return bytes;
}

// The text readers' frames, all at once when they are read (ReadOptions::on_frames).
Recording WithOneRun(Recording rec, const ReadOptions& options) {
  if (!options.on_frames || rec.frames == 0 || rec.markers.empty()) return rec;
  FrameRun run;
  for (const MarkerTrack& m : rec.markers) run.markers.push_back(&m);
  run.rate_hz = rec.rate_hz;
  run.recording_frames = rec.frames;
  run.count = rec.frames;
  run.resolution = rec.resolution;
  run.resolution_stated = rec.resolution_stated;
  options.on_frames(run);
  return rec;
}

}  // namespace

Recording ReadRecording(const std::string& path, const ReadOptions& options) {
  // A regular file is mapped: C3D decodes from the page cache and releases what it has read.
  std::optional<util::MappedFile> mapped = util::MappedFile::Open(path);
  util::LargeBuffer<uint8_t> file;
  if (!mapped) file = ReadWholeFile(path);
  const std::span<const uint8_t> bytes =
      mapped ? mapped->bytes() : std::span<const uint8_t>(file.data(), file.size());
  const Format format =
      options.format == Format::kAuto ? ChooseFormat(path, bytes) : options.format;
  if (format == Format::kC3d) {
    if (!mapped) return ReadC3d(bytes, path, options);
    if (options.defer_axes) {
      // The mapping outlives this call in Recording::deferred, which owns it.
      auto owner = std::make_shared<const util::MappedFile>(std::move(*mapped));
      const util::MappedFile* file = owner.get();
      return ReadC3dReleasing(
          file->bytes(), path, options,
          [file](uint64_t offset, uint64_t count) { file->Release(offset, count); }, owner);
    }
    return ReadC3dReleasing(bytes, path, options, [&](uint64_t offset, uint64_t count) {
      mapped->Release(offset, count);
    });
  }
  std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  if (text.find('\0') != std::string_view::npos) {
    throw InputError(path, FilePosition::Byte(text.find('\0')),
                     "a text file for format " + std::string(FormatName(format)), "a NUL byte");
  }
  if (format == Format::kCsv) return WithOneRun(ReadCsv(text, path, options), options);
  if (format == Format::kTrc) return WithOneRun(ReadTrc(text, path, options), options);
  return WithOneRun(ReadSeries(text, path, options), options);
}

}  // namespace mocapnoise
