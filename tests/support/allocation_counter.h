#pragma once

// Counts heap allocations made through malloc/realloc while a counter is alive.
//
// Why not Eigen's guard (EIGEN_RUNTIME_NO_MALLOC + set_is_malloc_allowed(false)): it reports
// through eigen_assert, which NDEBUG removes in the Release build the suite runs in, so on its
// own it cannot fail there. A test that
// links primer::test_allocation_counter gets -Wl,--wrap=malloc,--wrap=realloc
// (tests/support/CMakeLists.txt), so every call from our code and from Eigen's inline
// allocation functions passes through a counter that works in every build type.

namespace primer::testing {

class AllocationCounter {
 public:
  // Starts counting.
  AllocationCounter();
  // Stops counting.
  ~AllocationCounter();
  AllocationCounter(const AllocationCounter&) = delete;
  AllocationCounter& operator=(const AllocationCounter&) = delete;

  // malloc + realloc calls since construction.
  long count() const;
};

}  // namespace primer::testing
