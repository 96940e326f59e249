#pragma once
// What the commands that read a recording share: the recording argument and its reading
// options (analyze and inspect read it here; submit, stream and watch-dir send them along),
// and the usage error they report.

#include <CLI/CLI.hpp>
#include <optional>
#include <string>

#include "mocapnoise/error.h"
#include "mocapnoise/io.h"

namespace mocapnoise::cli {

// Usage mistakes of the local commands; a SpecError like the core's own (a request it cannot
// take), so they exit with status 2.
class UsageError : public SpecError {
 public:
  using SpecError::SpecError;
};

struct CommonInput {
  std::string path;
  std::string format = "auto";
  std::optional<double> rate_hz, tau0_s;

  // Throws UsageError for an unknown format or a bad or doubly given rate.
  ReadOptions Options() const;
};

// --format, --rate, --tau0: how a recording is read, for every command that reads one.
void AddReadOptions(CLI::App* cmd, CommonInput& in);

// FILE and AddReadOptions.
void AddInputOptions(CLI::App* cmd, CommonInput& in);

}  // namespace mocapnoise::cli
