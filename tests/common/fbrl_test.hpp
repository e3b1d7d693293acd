// Helpers shared by every fbrl test executable.
//
// Randomized tests draw their seed from fbrl::testing::seed(): a fixed default (so every run of
// the suite is reproducible) that FBRL_TEST_SEED in the environment overrides. When a test that
// asked for a seed fails, the listener in test_main.cpp prints it, so the failure can be replayed
// with FBRL_TEST_SEED=<seed>.
#pragma once

#include <cstdint>
#include <random>

namespace fbrl::testing {

/// The root seed of this test process (default 20190513, or FBRL_TEST_SEED).
std::uint64_t root_seed();

/// The seed of the running test: root_seed() mixed with `salt`, recorded for the failure report.
std::uint64_t seed(std::uint64_t salt = 0);

/// A 64-bit Mersenne Twister seeded with seed(salt).
inline std::mt19937_64 engine(std::uint64_t salt = 0) { return std::mt19937_64(seed(salt)); }

}  // namespace fbrl::testing
