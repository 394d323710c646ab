#include "support/allocation_counter.h"

#include <atomic>
#include <cstddef>

#include <Eigen/Core>

extern "C" {
void* __real_malloc(std::size_t size);
void* __real_realloc(void* pointer, std::size_t size);
}

namespace {

std::atomic<bool> g_counting{false};
std::atomic<long> g_count{0};

}  // namespace

extern "C" {
void* __wrap_malloc(std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_count.fetch_add(1, std::memory_order_relaxed);
  return __real_malloc(size);
}
void* __wrap_realloc(void* pointer, std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_count.fetch_add(1, std::memory_order_relaxed);
  return __real_realloc(pointer, size);
}
}

namespace primer::testing {

// Eigen's own guard (set_is_malloc_allowed) is deliberately not switched on here: in builds
// with assertions (the sanitizer build) it aborts on the first Eigen allocation, which would
// kill the tests that check this counter does see an allocation. The count is the check.
AllocationCounter::AllocationCounter() {
  g_count.store(0);
  g_counting.store(true);
}

AllocationCounter::~AllocationCounter() { g_counting.store(false); }

long AllocationCounter::count() const { return g_count.load(); }

}  // namespace primer::testing
