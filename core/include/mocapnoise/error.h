#pragma once
// Typed errors for bad input. Every reader throws InputError; nothing is ever returned as a
// silent zero or a NaN result.

#include <cstdint>
#include <stdexcept>
#include <string>

namespace mocapnoise {

// Where in a file something went wrong. Binary readers give a byte offset, text readers a
// 1-based line and column (column 0 = the whole line).
struct FilePosition {
  enum class Kind { kNone, kByte, kLine };
  Kind kind = Kind::kNone;
  uint64_t byte_offset = 0;
  uint64_t line = 0;
  uint64_t column = 0;

  static FilePosition None() { return {}; }
  static FilePosition Byte(uint64_t offset) { return {Kind::kByte, offset, 0, 0}; }
  static FilePosition Line(uint64_t line, uint64_t column = 0) {
    return {Kind::kLine, 0, line, column};
  }
  std::string ToString() const;  // "byte 5771", "line 4, column 3", ""
};

// Input that cannot be used: a corrupt or truncated file, a malformed row, a channel with
// too few valid samples. what() reads "FILE: POSITION: expected EXPECTED, found FOUND".
class InputError : public std::runtime_error {
 public:
  InputError(std::string file, FilePosition position, std::string expected, std::string found);

  const std::string& file() const { return file_; }
  const FilePosition& position() const { return position_; }
  const std::string& expected() const { return expected_; }
  const std::string& found() const { return found_; }

 private:
  std::string file_;
  FilePosition position_;
  std::string expected_;
  std::string found_;
};

}  // namespace mocapnoise
