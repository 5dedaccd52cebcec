// Test-only: the count of operator new calls, kept by the replacement operator new of
// test_no_heap.cpp for the whole test executable.
#pragma once

#include <atomic>

namespace napose_test {
extern std::atomic<long> g_new_calls;
}  // namespace napose_test
