// Counts calls of the global operator new in this test executable (alloc_counter.cpp replaces
// it), so tests can assert that a hot path allocates nothing once its workspace is warm.
#pragma once

#include <cstdint>

namespace fbrl::testing {

/// Number of global operator new / new[] calls so far in this process.
std::uint64_t allocation_count() noexcept;

}  // namespace fbrl::testing
