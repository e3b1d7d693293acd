#include <gtest/gtest.h>

#include "fbrl/bn/error.hpp"
#include "fbrl/domains/collision_avoidance.hpp"
#include "fbrl/domains/conformance.hpp"
#include "fbrl/domains/gridworld.hpp"
#include "fbrl/domains/presets.hpp"
#include "fbrl/domains/tiger.hpp"
#include "fbrl_test.hpp"

namespace fbrl::domains {
namespace {

ConformanceOptions options() {
  ConformanceOptions o;
  o.seed = testing::seed(10);
  return o;
}

class PresetConformance : public ::testing::TestWithParam<std::string> {};

TEST_P(PresetConformance, Conforms) {
  const FactoredDomain d = make_preset(GetParam());
  const ConformanceReport report = check_conformance(d, options());
  EXPECT_TRUE(report.ok()) << report.to_string();
  EXPECT_GE(report.passed.size(), 8u) << report.to_string();
}

INSTANTIATE_TEST_SUITE_P(AllPresets, PresetConformance, ::testing::ValuesIn(preset_names()),
                         [](const auto& param_info) {
                           std::string name = param_info.param;
                           for (char& c : name) c = c == '-' ? '_' : c;
                           return name;
                         });

TEST(Conformance, OtherParameterisations) {
  for (const FactoredDomain& d :
       {make_tiger({.k = 3, .episodic = false}),
        make_collision_avoidance({.width = 5, .height = 5, .num_obstacles = 2}),
        make_collision_avoidance({.width = 4, .height = 1}), make_gridworld({.size = 3}),
        make_gridworld({.size = 4}), make_gridworld({.size = 6})}) {
    const ConformanceReport report = check_conformance(d, options());
    EXPECT_TRUE(report.ok()) << report.to_string();
  }
}

TEST(Conformance, PresetNames) {
  EXPECT_EQ(make_preset("tiger").state_space.size(), 2);
  EXPECT_EQ(make_preset("factored-tiger").state_space.size(), 256);
  EXPECT_EQ(make_preset("collision-avoidance").state_space.size(), 343);
  EXPECT_EQ(make_preset("gridworld").state_space.size(), 150);
  EXPECT_EQ(make_preset("gridworld-7").state_space.size(), 490);
  try {
    (void)make_preset("pacman");
    FAIL() << "no throw";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("factored-tiger"), std::string::npos);
  }
}

TEST(Conformance, DetectsARowNotSummingToOne) {
  FactoredDomain d = make_tiger();
  d.true_model[tiger::kListen].table(1).set(0, 0, 0.5);  // hear row (0.5, 0.15)
  const ConformanceReport report = check_conformance(d, options());
  ASSERT_FALSE(report.ok());
  EXPECT_NE(report.to_string().find("shape"), std::string::npos) << report.to_string();
  EXPECT_THROW(require_conformance(d, options()), Error);
}

TEST(Conformance, DetectsAPriorWithoutSupport) {
  FactoredDomain d = make_tiger({.prior_correct = 1.0});  // the prior rules out mishearing
  const ConformanceReport report = check_conformance(d, options());
  ASSERT_FALSE(report.ok());
  EXPECT_NE(report.to_string().find("prior-support"), std::string::npos) << report.to_string();
}

TEST(Conformance, DetectsABadPriorCallback) {
  FactoredDomain d = make_gridworld();
  d.prior_counts = [](int, int, std::span<const int>, bn::CountTable& out) {
    out = bn::CountTable(1, 2, 0.0);  // the wrong shape
  };
  const ConformanceReport report = check_conformance(d, options());
  ASSERT_FALSE(report.ok());
  EXPECT_NE(report.to_string().find("FAIL  prior:"), std::string::npos) << report.to_string();
}

TEST(Conformance, DetectsNondeterminismAndRewardRange) {
  FactoredDomain d = make_tiger();
  auto calls = std::make_shared<int>(0);
  d.reward = [calls](std::span<const int>, int, std::span<const int>) {
    return 50.0 * (*calls)++;  // depends on hidden state, spans > 110
  };
  const ConformanceReport report = check_conformance(d, options());
  const std::string text = report.to_string();
  EXPECT_NE(text.find("FAIL  determinism"), std::string::npos) << text;
  EXPECT_NE(text.find("FAIL  rewards"), std::string::npos) << text;
}

TEST(Conformance, SamplingSupportOfOneNetwork) {
  bn::Network net(bn::TwoSliceStructure({2}, {3}));
  net.set_parents(0, {0});
  const std::vector<double> r0{0.5, 0.0, 0.5}, r1{0.0, 0.0, 1.0};
  net.table(0).set_row(0, r0);
  net.table(0).set_row(1, r1);
  bn::Rng rng(testing::seed(11));
  EXPECT_TRUE(check_sampling_support(net, 100, 10, rng).empty());
  EXPECT_FALSE(check_prior_table(bn::CountTable(2, 3, 0.0), 2, 3, "t").empty());
  EXPECT_TRUE(check_prior_table(bn::CountTable(2, 3, 1.0), 2, 3, "t").empty());
  EXPECT_FALSE(check_prior_table(bn::CountTable(2, 3, 1.0), 4, 3, "t").empty());
}

}  // namespace
}  // namespace fbrl::domains
