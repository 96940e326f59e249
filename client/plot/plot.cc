#include "plot/plot.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "mocapnoise/error.h"
#include "plot/plot_axes.h"
#include "plot/plot_dynamic.h"
#include "plot/plot_layout.h"
#include "plot/plot_panel.h"
#include "plot/plot_text.h"

namespace mocapnoise::cli {

namespace {

using nlohmann::json;

constexpr double kHeaderHeight = 50;

// "static_two_markers.c3d — 36000 frames at 120 Hz — page 1 of 3", file name only.
std::string Header(const json& analysis, size_t page, size_t pages) {
  const json& in = analysis.value("input", json::object());
  std::string s = plot::FileName(in.value("path", std::string()));
  if (in.contains("frames") && in.contains("rate_hz")) {
    s += " — " + std::to_string(in.value("frames", 0)) + " frames at " +
         plot::TrimmedValue(in.value("rate_hz", 0.0)) + " Hz";
  }
  if (pages > 1) s += " — page " + std::to_string(page + 1) + " of " + std::to_string(pages);
  return s;
}

// On a plot of several pages: which files hold the pages.
std::string PageList(const std::string& path, size_t pages) {
  if (pages <= 1) return "";
  std::string s = "pages: " + plot::FileName(plot::PagePath(path, 1)) + ", " +
                  plot::FileName(plot::PagePath(path, 2));
  if (pages > 2) s += (pages > 3 ? " … " : ", ") + plot::FileName(plot::PagePath(path, int(pages)));
  return s + " (" + std::to_string(plot::kRowsPerPage) + " rows a page)";
}

std::string Page(const json& analysis, const plot::Layout& layout, size_t page,
                 const std::string& path) {
  const size_t pages = std::max<size_t>(1, layout.pages.size());
  const auto& slots =
      layout.pages.empty() ? std::vector<std::optional<plot::PanelRef>>{} : layout.pages[page];
  const size_t cols = size_t(layout.columns);
  const size_t rows = std::max<size_t>(1, (slots.size() + cols - 1) / cols);
  const double width = double(cols) * plot::kPanelWidth;
  const double height = kHeaderHeight + double(rows) * plot::kPanelHeight;
  std::ostringstream svg;
  svg.precision(6);
  const std::string header = Header(analysis, page, pages);
  svg << "<svg xmlns='http://www.w3.org/2000/svg' width='" << width << "' height='" << height
      << "' viewBox='0 0 " << width << " " << height
      << "' font-family='DejaVu Sans, Arial, sans-serif'>\n<title>" << plot::XmlEscaped(header)
      << "</title>\n<rect width='100%' height='100%' fill='white'/>\n"
      << "<text class='header' x='10' y='22' font-size='15' font-weight='bold'>"
      << plot::XmlEscaped(header) << "</text>\n";
  const std::string list = PageList(path, pages);
  if (!list.empty()) {
    svg << "<text class='header' x='10' y='40' font-size='11' fill='#555'>"
        << plot::XmlEscaped(list) << "</text>\n";
  }
  if (slots.empty()) {
    svg << "<text x='10' y='80' font-size='13'>no channel has a curve to plot</text>\n";
  }
  const json& channels = analysis.at("channels");
  const double rate = analysis.value("input", json::object()).value("rate_hz", 0.0);
  const double tau0_s = rate > 0 ? 1 / rate : 1.0;
  for (size_t i = 0; i < slots.size(); ++i) {
    if (!slots[i]) continue;
    const json& channel = channels.at(slots[i]->channel);
    const auto check = analysis.find("room_check");
    const plot::PanelSpec spec{
        &channel,
        slots[i]->estimator,
        tau0_s,
        int(i),
        check != analysis.end() && check->is_object() ? &*check : nullptr,
        plot::BaselineMarks(analysis, channel.value("name", std::string()), slots[i]->estimator)};
    const size_t row = i / cols, column = i % cols;  // the grid position of slot i
    plot::DrawPanel(svg, spec, double(column) * plot::kPanelWidth,
                    kHeaderHeight + double(row) * plot::kPanelHeight);
  }
  svg << "</svg>\n";
  return svg.str();
}

}  // namespace

std::vector<std::string> PlotPages(const json& analysis, const std::string& path) {
  const plot::Layout layout = plot::LayOut(analysis);
  std::vector<std::string> pages;
  const size_t n = std::max<size_t>(1, layout.pages.size());
  for (size_t p = 0; p < n; ++p) pages.push_back(Page(analysis, layout, p, path));
  return pages;
}

std::string JobPlot(const json& analysis, const std::string& path) {
  plot::Layout layout = plot::LayOut(analysis);
  if (layout.pages.size() > 1) {
    // Every page's grid, rows kept whole, as the one page of a tall plot.
    const size_t cols = size_t(layout.columns);
    std::vector<std::optional<plot::PanelRef>> all;
    for (auto& page : layout.pages) {
      all.insert(all.end(), page.begin(), page.end());
      all.resize((all.size() + cols - 1) / cols * cols);
    }
    layout.pages = {std::move(all)};
  }
  std::string adev = Page(analysis, layout, 0, path);
  if (!plot::HasDynamic(analysis)) return adev;
  // Both documents side by side in one: each keeps its own coordinates as a nested <svg> at
  // its place (SVG 1.1 §5.1.2); only the ADEV panels have ids (clip0, clip1, ...).
  const std::string dynamic = plot::DynamicPlot(analysis);
  auto size = [](const std::string& doc, const char* attr) {
    const size_t at = doc.find(std::string(" ") + attr + "='");
    return at == std::string::npos ? 0.0 : std::stod(doc.substr(at + std::strlen(attr) + 3));
  };
  auto nested = [](const std::string& doc, double x) {
    std::ostringstream at;
    at << "<svg x='" << x << "' y='0'";
    return at.str() + doc.substr(doc.find("<svg") + 4);
  };
  const double w1 = size(adev, "width"), w2 = size(dynamic, "width");
  const double height = std::max(size(adev, "height"), size(dynamic, "height"));
  std::ostringstream svg;
  svg.precision(6);
  svg << "<svg xmlns='http://www.w3.org/2000/svg' width='" << w1 + w2 << "' height='" << height
      << "' viewBox='0 0 " << w1 + w2 << " " << height << "'>\n"
      << "<rect width='100%' height='100%' fill='white'/>\n"
      << nested(adev, 0) << nested(dynamic, w1) << "</svg>\n";
  return svg.str();
}

std::vector<std::string> WritePlot(const json& analysis, const std::string& path) {
  const std::vector<std::string> pages = PlotPages(analysis, path);
  std::vector<std::string> written;
  for (size_t p = 0; p < pages.size(); ++p) {
    const std::string file = plot::PagePath(path, int(p + 1));
    std::ofstream out(file, std::ios::trunc);
    if (!out) throw Error("cannot write " + file);
    out << pages[p];
    if (!out.flush()) throw Error("cannot write " + file);
    written.push_back(file);
  }
  RemoveStalePages(path, pages.size());
  return written;
}

std::vector<std::string> RemoveStalePages(const std::string& path, size_t pages) {
  namespace fs = std::filesystem;
  // The page pattern of PagePath: page K of "dir/p.svg" is "dir/p-K.svg" (K >= 2, written
  // without leading zeros); split page 2's name around its "2".
  const fs::path page2 = plot::PagePath(path, 2);
  const std::string name2 = page2.filename().string();
  const size_t at = name2.rfind("-2");
  if (at == std::string::npos) return {};
  const std::string prefix = name2.substr(0, at + 1), suffix = name2.substr(at + 2);
  const fs::path dir = page2.has_parent_path() ? page2.parent_path() : fs::path(".");
  std::vector<std::pair<unsigned long, std::string>> removed;  // by page number
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() <= prefix.size() + suffix.size() || !name.starts_with(prefix) ||
        !name.ends_with(suffix)) {
      continue;
    }
    const std::string digits =
        name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
    bool number = !digits.empty() && digits[0] != '0' && digits.size() < 10;
    for (char c : digits) number = number && std::isdigit(static_cast<unsigned char>(c));
    if (!number) continue;
    const unsigned long page = std::stoul(digits);
    std::error_code file_ec;
    if (page <= std::max<size_t>(pages, 1) || !e.is_regular_file(file_ec)) continue;
    const fs::path stale = page2.has_parent_path() ? dir / name : fs::path(name);
    if (fs::remove(stale, file_ec)) removed.emplace_back(page, stale.string());
  }
  std::sort(removed.begin(), removed.end());
  std::vector<std::string> files;
  for (auto& [page, file] : removed) files.push_back(std::move(file));
  return files;
}

std::string PagesWritten(const std::vector<std::string>& files) {
  if (files.size() <= 1) return "";
  return "wrote the plot in " + std::to_string(files.size()) + " pages: " + files[0] +
         (files.size() > 2 ? ", " + files[1] + " … " : ", ") + files.back();
}

}  // namespace mocapnoise::cli
