#include "output_args.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>

#include "local_input.h"
#include "mocapnoise/error.h"
#include "plot/plot.h"
#include "plot/plot_dynamic.h"
#include "plot/plot_layout.h"
#include "table.h"

namespace mocapnoise::cli {

namespace {

// Writes FILE through FILE.tmp-PID and a rename, so readers never see a partial file. A path
// that exists and is not a regular file (/dev/null, a FIFO, a terminal) is written as it is:
// renaming over it would replace the device with a file (as root, /dev/null itself).
void WriteReplacing(const std::string& path, const std::function<void(std::ostream&)>& write) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
    std::ofstream out(path, std::ios::binary);
    if (!out) throw Error("cannot write " + path + ": " + std::strerror(errno));
    write(out);
    out.flush();
    if (!out) throw Error("cannot write " + path);
    return;
  }
  const std::string tmp = path + ".tmp-" + std::to_string(getpid());
  {
    std::ofstream file(tmp, std::ios::trunc | std::ios::binary);
    if (!file) throw Error("cannot write " + tmp + ": " + std::strerror(errno));
    try {
      write(file);
      file.close();
    } catch (...) {
      std::remove(tmp.c_str());
      throw;
    }
    if (!file) {
      std::remove(tmp.c_str());
      throw Error("cannot write " + tmp + " (disk full?)");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    std::remove(tmp.c_str());
    throw Error("cannot replace " + path + ": " + reason);
  }
}

}  // namespace

void OutputArgs::Check() const {
  if (json && csv) throw UsageError("give --json or --csv, not both");
}

void AddOutputOptions(CLI::App* cmd, OutputArgs& o, const std::string& json_help) {
  cmd->add_flag("--json", o.json, json_help);
  cmd->add_flag("--csv", o.csv,
                "CSV: the curves (one row per channel, estimator and tau), then the fit and the "
                "PSD as further sections (docs/method.md §9.5)");
  cmd->add_option("-o,--output", o.output,
                  "Write to FILE instead of standard output (replaced whole, via a temporary "
                  "file, only when the output is complete)");
  cmd->add_option("--plot", o.plot, kPlotOptionHelp);
  cmd->add_flag("--strict", o.strict,
                "Exit 7 when a channel was not analysed in full (dead, too short) or a C3D "
                "model output was skipped, and 6 when the recording is not static");
}

void WriteOutput(const OutputArgs& o, const std::function<void(std::ostream&)>& write) {
  if (o.output.empty() || o.output == "-") {
    write(std::cout);
    std::cout.flush();
  } else {
    WriteReplacing(o.output, write);
  }
}

void WriteAnalysis(const nlohmann::json& analysis, const OutputArgs& o) {
  o.Check();
  if (!o.plot.empty()) {
    const std::vector<std::string> pages = PlotPages(analysis, o.plot);
    std::vector<std::string> files;
    for (size_t page = 0; page < pages.size(); ++page) {
      files.push_back(plot::PagePath(o.plot, static_cast<int>(page + 1)));
      WriteReplacing(files.back(), [&](std::ostream& svg) { svg << pages[page]; });
    }
    if (const std::string note = PagesWritten(files); !note.empty()) {
      std::cerr << "mocapnoise: " << note << "\n";
    }
    // An earlier plot at this path with more pages: its further pages would look current.
    const std::vector<std::string> stale = RemoveStalePages(o.plot, pages.size());
    if (!stale.empty()) {
      std::cerr << "mocapnoise: removed " << stale.size()
                << " page(s) of an earlier plot: " << stale.front()
                << (stale.size() > 1 ? " … " + stale.back() : "") << "\n";
    }
    if (plot::HasDynamic(analysis)) {  // --dynamic: the noise over time, beside the pages
      const std::string file = plot::DynamicPlotPath(o.plot);
      WriteReplacing(file, [&](std::ostream& svg) { svg << plot::DynamicPlot(analysis); });
      std::cerr << "mocapnoise: wrote the dynamic Allan deviation plot " << file << "\n";
    }
  }
  WriteOutput(o, [&](std::ostream& out) {
    if (o.json) {
      out << analysis.dump(1) << "\n";
    } else if (o.csv) {
      WriteAnalysisCsv(analysis, out);
    } else {
      WriteAnalysisTable(analysis, out);
    }
  });
}

}  // namespace mocapnoise::cli
