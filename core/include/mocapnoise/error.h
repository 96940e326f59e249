#pragma once
// The project's error family. Everything mocapnoise throws on purpose is an Error; which kind
// says whose mistake it is, and so what the programs' exit status (ExitCodeFor) and the
// server's gRPC code are (KindOf, the one classification both use). Nothing is ever returned as a
// silent zero or a NaN result.

#include <cstdint>
#include <exception>
#include <stdexcept>
#include <string>

namespace mocapnoise {

// Base of every error the project throws on purpose. what() is the whole message, written for
// the person who can fix it; callers print it as it is.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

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
// The data is at fault, not the program: report it and do not retry with the same file.
class InputError : public Error {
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

// A value the caller chose that is not valid: a spec word (--estimator, --taus, --fit), an
// option out of range, arguments a function cannot take. what() names the option (as its CLI
// flag where there is one) and what it accepts. The request is at fault: report it; the same
// request fails again.
class SpecError : public Error {
 public:
  using Error::Error;
};

// A deployment's configuration that is not valid: a server flag, config-file key or
// environment variable, its token or TLS files. what() names the key and where its value came
// from. The operator is at fault, never a client: the server refuses to start.
class ConfigError : public Error {
 public:
  using Error::Error;
};

// Thrown by Analyze when its ProgressSink reports cancellation. Not a failure: the caller
// asked for it (or is shutting down), and there is no partial result.
class Cancelled : public Error {
 public:
  Cancelled() : Error("analysis cancelled") {}
};

// What kind of failure an exception is, for the mappings to exit statuses and status codes.
enum class ErrorKind {
  kInput,        // InputError
  kSpec,         // SpecError
  kConfig,       // ConfigError
  kCancelled,    // Cancelled
  kOutOfMemory,  // std::bad_alloc
  kOther,        // anything else: a bug, or the system (disk, network)
};
ErrorKind KindOf(const std::exception& e);

// Process exit statuses that both programs give an error (README "Exit status"; the CLI adds
// its remote and result statuses, client/exit_codes.h).
constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;  // anything else: a bug, the system, a cancelled analysis
constexpr int kExitUsage = 2;    // invalid input or usage, or a bad server configuration

// The one mapping of an error kind to the exit status of `mocapnoise` and `mocapnoised`: what
// the user or operator must fix (input, spec, configuration) is kExitUsage, the rest
// kExitFailure.
int ExitCodeFor(ErrorKind kind);

}  // namespace mocapnoise
