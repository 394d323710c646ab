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

AllocationCounter::AllocationCounter() {
  g_count.store(0);
  g_counting.store(true);
#ifdef PRIMER_CHECK_MALLOC
  Eigen::internal::set_is_malloc_allowed(false);
#endif
}

AllocationCounter::~AllocationCounter() {
#ifdef PRIMER_CHECK_MALLOC
  Eigen::internal::set_is_malloc_allowed(true);
#endif
  g_counting.store(false);
}

long AllocationCounter::count() const { return g_count.load(); }

}  // namespace primer::testing
