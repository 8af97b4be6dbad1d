// Reading a design (P then Z, 72 numbers row by row) as written by `nlhinf synthesize --format txt`,
// shared by the C++ programs in bench/.
#pragma once

#include <cstdio>
#include <fstream>

#include "nlhinf/types.hpp"

// Reads P and Z from path; on failure prints why and returns false (P, Z unspecified). Whether
// they are symmetric is checked by the HinfRegulator constructor (nlhinf::ArgumentError).
inline bool read_design(const char* path, nlhinf::Mat<6>& P, nlhinf::Mat<6>& Z) {
  std::ifstream in(path);
  if (!in) {
    std::fprintf(stderr, "could not open the design file %s\n", path);
    return false;
  }
  for (int i = 0; i < 36; ++i) in >> P(i / 6, i % 6);
  for (int i = 0; i < 36; ++i) in >> Z(i / 6, i % 6);
  if (!in) {
    std::fprintf(stderr, "could not read 72 numbers (P then Z) from %s\n", path);
    return false;
  }
  return true;
}
