// FilePosition, InputError, KindOf and ExitCodeFor (mocapnoise/error.h).

#include "mocapnoise/error.h"

#include <new>

namespace mocapnoise {

std::string FilePosition::ToString() const {
  switch (kind) {
    case Kind::kByte:
      return "byte " + std::to_string(byte_offset);
    case Kind::kLine:
      return column ? "line " + std::to_string(line) + ", column " + std::to_string(column)
                    : "line " + std::to_string(line);
    default:
      return "";
  }
}

namespace {
std::string ErrorText(const std::string& file, const FilePosition& pos, const std::string& expected,
                      const std::string& found) {
  std::string where = pos.ToString();
  return file + ": " + (where.empty() ? "" : where + ": ") + "expected " + expected + ", found " +
         found;
}
}  // namespace

InputError::InputError(std::string file, FilePosition position, std::string expected,
                       std::string found)
    : Error(ErrorText(file, position, expected, found)),
      file_(std::move(file)),
      position_(position),
      expected_(std::move(expected)),
      found_(std::move(found)) {}

ErrorKind KindOf(const std::exception& e) {
  if (dynamic_cast<const InputError*>(&e)) return ErrorKind::kInput;
  if (dynamic_cast<const SpecError*>(&e)) return ErrorKind::kSpec;
  if (dynamic_cast<const ConfigError*>(&e)) return ErrorKind::kConfig;
  if (dynamic_cast<const Cancelled*>(&e)) return ErrorKind::kCancelled;
  if (dynamic_cast<const std::bad_alloc*>(&e)) return ErrorKind::kOutOfMemory;
  return ErrorKind::kOther;
}

int ExitCodeFor(ErrorKind kind) {
  switch (kind) {  // no default: a new kind must be given its status here
    case ErrorKind::kInput:
    case ErrorKind::kSpec:
    case ErrorKind::kConfig:
      return kExitUsage;
    case ErrorKind::kCancelled:
    case ErrorKind::kOutOfMemory:
    case ErrorKind::kOther:
      return kExitFailure;
  }
  return kExitFailure;
}

}  // namespace mocapnoise
