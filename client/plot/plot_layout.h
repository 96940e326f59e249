#pragma once
// Which panels a plot has and how they are laid out: one panel per channel and estimator, in
// a grid, split into pages of at most kRowsPerPage rows, each page its own SVG file.

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace mocapnoise::cli::plot {

// A page holds at most kRowsPerPage rows of at most kMaxColumns panels (16 panels, 3 120 x
// 1 650 px at most): a 26-marker file (78 channels) gives 7 pages of 3 x 4 panels.
inline constexpr int kRowsPerPage = 4;
inline constexpr int kMaxColumns = 4;

struct PanelRef {
  size_t channel = 0;     // index into analysis.channels
  std::string estimator;  // key of channels[channel].curves
};

struct Layout {
  int columns = 1;
  // Per page, the grid row by row; an empty slot ends a channel's row early.
  std::vector<std::vector<std::optional<PanelRef>>> pages;
};

// One estimator: the channels flow in rows of up to 3 (a marker's x, y, z side by side).
// Several: one row per channel with a column per estimator (wrapped at kMaxColumns, each
// channel starting a new row). Channels without curves get no panel.
Layout LayOut(const nlohmann::json& analysis);

// The file of page `page` (1-based) of a plot written to `path`: page 1 is `path` itself,
// page k > 1 is `path` with "-k" before its extension (plot.svg, plot-2.svg, plot-3.svg, ...).
std::string PagePath(const std::string& path, int page);

}  // namespace mocapnoise::cli::plot
