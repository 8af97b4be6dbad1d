// A heap-allocation counter for the tests: every operator new of the test program goes through
// it (allocation_counter.cpp), so a test can assert that a hot path allocates nothing.
#pragma once

#include <atomic>

namespace test {

long allocations();

// Counts the allocations made while it lives (from any thread).
class CountAllocations {
 public:
  CountAllocations() : start_(allocations()) {}
  long count() const { return allocations() - start_; }

 private:
  long start_;
};

}  // namespace test
