#include "support/refdata.h"

#include <zlib.h>

#include <fstream>
#include <sstream>
#include <stdexcept>

namespace mocapnoise::testing {

std::optional<std::filesystem::path> RefdataRoot() {
  std::filesystem::path p = std::filesystem::path("..") / "shared" / "refdata";
  if (std::filesystem::is_directory(p)) return p;
  return std::nullopt;
}

std::string ReadText(const std::filesystem::path& path) {
  if (path.extension() == ".gz") {
    gzFile f = gzopen(path.c_str(), "rb");
    if (!f) throw std::runtime_error("cannot open " + path.string());
    std::string out;
    char buf[1 << 16];
    int n;
    while ((n = gzread(f, buf, sizeof buf)) > 0) out.append(buf, size_t(n));
    gzclose(f);
    return out;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path.string());
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<double> ReadNumbers(const std::filesystem::path& path) {
  std::istringstream in(ReadText(path));
  std::vector<double> out;
  std::string line;
  while (std::getline(in, line)) {
    size_t start = line.find_first_not_of(" \t\r");
    if (start == std::string::npos || line[start] == '#') continue;
    out.push_back(std::stod(line.substr(start)));
  }
  return out;
}

Stable32Table ReadStable32Table(const std::filesystem::path& path) {
  std::istringstream in(ReadText(path));
  Stable32Table t;
  std::string line;
  while (std::getline(in, line)) {
    if (line.find("Frequency Data Points") != std::string::npos) t.frequency_data = true;
    size_t start = line.find_first_not_of(" \t\r");
    if (start == std::string::npos || line[start] == '#') continue;
    std::istringstream fields(line);
    Stable32Row r;
    if (fields >> r.m >> r.tau_s >> r.terms >> r.alpha >> r.lo >> r.dev >> r.hi)
      t.rows.push_back(r);
  }
  return t;
}

}  // namespace mocapnoise::testing
