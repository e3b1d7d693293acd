#include <gtest/gtest.h>

#include "fbrl/bn/random.hpp"
#include "fbrl_test.hpp"

TEST(DomainsSmoke, DerivedSeedsDiffer) {
  EXPECT_NE(fbrl::bn::derive_seed(fbrl::testing::seed(), 0),
            fbrl::bn::derive_seed(fbrl::testing::seed(), 1));
}
