#pragma once
// What the local commands (analyze, inspect) share: the recording argument and its reading
// options, and the usage error they report.

#include <CLI/CLI.hpp>
#include <optional>
#include <stdexcept>
#include <string>

#include "mocapnoise/io.h"

namespace mocapnoise::cli {

// Usage mistakes; like std::invalid_argument from the core (a request it cannot take), they
// exit with status 2.
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct CommonInput {
  std::string path;
  std::string format = "auto";
  std::optional<double> rate_hz, tau0_s;

  // Throws UsageError for an unknown format or a bad or doubly given rate.
  ReadOptions Options() const;
};

// FILE, --format, --rate, --tau0.
void AddInputOptions(CLI::App* cmd, CommonInput& in);

}  // namespace mocapnoise::cli
