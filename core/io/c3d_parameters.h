#pragma once
// The parameter section of a C3D file as a GROUP:NAME table (internal to core/io).

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "io/c3d_bytes.h"

namespace mocapnoise::c3d {

struct Parameter {
  int group_id = 0;
  std::string name;
  int type = 0;  // kTypeChar, kTypeByte, kTypeInt16 or kTypeFloat
  std::vector<int> dims;
  uint64_t data_offset = 0;
  uint64_t data_bytes = 0;
};

class ParameterTable {
 public:
  explicit ParameterTable(const C3dBytes& b) : b_(b) {}

  // Walks the parameter records of the section [start, end). Stops at a zero name length, a
  // zero next offset or a pointer outside the section; every step moves strictly forward, so
  // the walk is bounded by the section size. Throws InputError on a corrupt record.
  // Returns the end of the last record read.
  uint64_t Parse(uint64_t start, uint64_t end, std::vector<std::string>* warnings);

  // "GROUP:NAME" in upper case; nullptr when absent.
  const Parameter* Find(const std::string& key) const;

  // Element i as a number. int16 is read unsigned when `unsigned_int` (counts, pointers).
  std::optional<double> Number(const std::string& key, size_t i = 0,
                               bool unsigned_int = true) const;

  // A character parameter's strings (one per column of a 2-D array), trailing blanks dropped.
  std::vector<std::string> Strings(const std::string& key) const;

 private:
  // Reads the type, dimensions and data extent of the parameter record whose body starts
  // at `body` (the byte after its next-record offset).
  Parameter ReadParameter(int group_id, std::string name, uint64_t body, uint64_t end) const;

  const C3dBytes& b_;
  std::map<std::string, Parameter> table_;
};

}  // namespace mocapnoise::c3d
