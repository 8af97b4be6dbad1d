// The small harness shared by the C++ tests: a heap-allocation counter (every operator new of the
// test program goes through it) and expect() with a closing "N passed, N failed" line.
// Include it in exactly one translation unit per test program.
#pragma once

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <string>

#include "nlhinf/types.hpp"

inline std::atomic<long> g_allocations{0};

void* operator new(std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace test {

inline int passed = 0, failed = 0;

inline void expect(bool ok, const std::string& what) {
  if (ok) {
    ++passed;
  } else {
    ++failed;
    std::printf("FAILED: %s\n", what.c_str());
  }
}

// The closing line ctest-style runners read, and the exit code.
inline int finish() {
  std::printf("%d passed, %d failed\n", passed, failed);
  return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}

// A symmetric positive definite 6×6 matrix (diagonally dominant) for tests before synthesis.
inline nlhinf::Mat<6> spd(double diag, double off) {
  nlhinf::Mat<6> A = nlhinf::Mat<6>::Constant(off);
  A.diagonal().setConstant(diag);
  return A;
}

}  // namespace test
