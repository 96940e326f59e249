#pragma once
// SVG plots of analysis results, rendered from the analysis JSON (schema mocapnoise.analysis/1)
// so that `result --plot` of a job draws what `analyze --plot` draws: one log-log panel per
// channel and estimator with its confidence band (its level in the legend), slope reference
// lines, and the fit's components and total; a grid split into pages past a limit
// (plot_layout.h).

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace mocapnoise::cli {

// The help of every command's --plot option.
inline constexpr const char* kPlotOptionHelp =
    "Write SVG plots to FILE.svg: a panel per channel and estimator, 4 rows a page;\n"
    "further pages go to FILE-2.svg, FILE-3.svg, ... (README: Plots)";

// One SVG document per page. `path` is where page 1 goes; only its file name and those of
// the further pages (PagePath) appear, in the page header.
std::vector<std::string> PlotPages(const nlohmann::json& analysis, const std::string& path);

// The whole plot as one SVG document (the web interface's job download): with one page and no
// dynamic ADEV exactly what `result --plot path` writes to `path`; else every page's panels on
// one tall page, with the dynamic Allan deviation (plot_dynamic.h) beside them.
std::string JobPlot(const nlohmann::json& analysis, const std::string& path);

// Writes the pages to `path`, then `path` with -2, -3, ... before the extension, and removes
// the stale pages of an earlier, longer plot at the same path (RemoveStalePages); returns the
// files written. Throws mocapnoise::Error when a file cannot be written.
std::vector<std::string> WritePlot(const nlohmann::json& analysis, const std::string& path);

// Removes the files beside `path` named as its pages after `pages` (PagePath(path, K) for
// K > pages, K written without leading zeros) and nothing else; returns them, by page.
std::vector<std::string> RemoveStalePages(const std::string& path, size_t pages);

// For standard error after WritePlot: "" for one file, else "wrote the plot in 7 pages: p.svg,
// p-2.svg … p-7.svg".
std::string PagesWritten(const std::vector<std::string>& files);

}  // namespace mocapnoise::cli
