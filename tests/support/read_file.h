#pragma once
// A whole file as bytes, for tests that compare what was written ("" when it cannot be read).

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace mocapnoise::testing {

inline std::string ReadAll(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace mocapnoise::testing
