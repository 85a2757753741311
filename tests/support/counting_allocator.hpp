// The heap-allocation counter of the test_allocations executable.
//
// support/counting_allocator.cpp replaces the global operator new and delete with versions
// that count calls; it is linked into test_allocations only (see tests/CMakeLists.txt), so
// every other test executable keeps the sanitizers' own new/delete checks.
#pragma once

#include <cstddef>

namespace miqd::test {

/// Calls of the global operator new (and new[]) so far, on any thread.
std::size_t allocations() noexcept;

}  // namespace miqd::test
