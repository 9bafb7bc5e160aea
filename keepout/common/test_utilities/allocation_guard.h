#pragma once

// A test's proof that code allocates nothing (after Drake's limit_malloc). Linking the
// keepout_allocation_guard library into a test binary replaces the global operator new with one
// that counts; a guard reads the count around the code under test.

namespace keepout::testing {

/// Number of operator new calls in this process so far.
long AllocationCount();

class AllocationGuard {
 public:
  AllocationGuard() : start_(AllocationCount()) {}
  /// Allocations since the guard was made.
  long allocations() const { return AllocationCount() - start_; }

 private:
  long start_;
};

}  // namespace keepout::testing
