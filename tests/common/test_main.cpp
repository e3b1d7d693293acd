#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "fbrl_test.hpp"

namespace fbrl::testing {
namespace {

std::vector<std::uint64_t>& seeds_of_current_test() {
  static std::vector<std::uint64_t> seeds;
  return seeds;
}

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Prints every seed a failing test drew, and the variable that replays it.
class SeedReporter : public ::testing::EmptyTestEventListener {
  void OnTestStart(const ::testing::TestInfo&) override { seeds_of_current_test().clear(); }
  void OnTestEnd(const ::testing::TestInfo& info) override {
    if (!info.result()->Failed() || seeds_of_current_test().empty()) return;
    std::fprintf(stderr, "[  SEED    ] %s.%s drew seeds:", info.test_suite_name(), info.name());
    for (auto s : seeds_of_current_test()) std::fprintf(stderr, " %llu", (unsigned long long)s);
    std::fprintf(stderr, " (root seed %llu; rerun with FBRL_TEST_SEED=%llu)\n",
                 (unsigned long long)root_seed(), (unsigned long long)root_seed());
  }
};

}  // namespace

std::uint64_t root_seed() {
  static const std::uint64_t root = [] {
    const char* env = std::getenv("FBRL_TEST_SEED");
    return env != nullptr ? std::strtoull(env, nullptr, 10) : 20190513ULL;
  }();
  return root;
}

std::uint64_t seed(std::uint64_t salt) {
  const std::uint64_t s = splitmix64(root_seed() ^ splitmix64(salt));
  seeds_of_current_test().push_back(s);
  return s;
}

}  // namespace fbrl::testing

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ::testing::UnitTest::GetInstance()->listeners().Append(new fbrl::testing::SeedReporter);
  return RUN_ALL_TESTS();
}
