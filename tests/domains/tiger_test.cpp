#include <gtest/gtest.h>

#include "fbrl/bn/error.hpp"
#include "fbrl/domains/tiger.hpp"
#include "fbrl_test.hpp"

namespace fbrl::domains {
namespace {

using namespace tiger;

TEST(Tiger, DoorRewardsAndListenCost) {
  const TigerParams p;
  EXPECT_EQ(tiger_reward(p, kLeft, kOpenLeft), -100.0);
  EXPECT_EQ(tiger_reward(p, kLeft, kOpenRight), 10.0);
  EXPECT_EQ(tiger_reward(p, kRight, kOpenRight), -100.0);
  EXPECT_EQ(tiger_reward(p, kRight, kOpenLeft), 10.0);
  EXPECT_EQ(tiger_reward(p, kRight, kListen), -1.0);
  const FactoredDomain d = make_tiger();
  const std::vector<int> left{kLeft}, right{kRight};
  EXPECT_EQ(d.reward(left, kOpenLeft, right), -100.0);
  EXPECT_EQ(d.reward(right, kOpenLeft, left), 10.0);
  EXPECT_EQ(d.reward(left, kListen, left), -1.0);
  EXPECT_TRUE(d.terminal(left, kOpenRight, right));
  EXPECT_FALSE(d.terminal(left, kListen, left));
  EXPECT_DOUBLE_EQ(d.reward_range, 110.0);
  EXPECT_FALSE(make_tiger({.episodic = false}).terminal(left, kOpenRight, right));
}

TEST(Tiger, ListenAccuracy) {
  const FactoredDomain d = make_tiger();
  const bn::Network& listen = d.true_model[kListen];
  // values = [tiger, tiger', hear]
  EXPECT_DOUBLE_EQ(listen.probability(std::vector<int>{kLeft, kLeft, kLeft}), 0.85);
  EXPECT_DOUBLE_EQ(listen.probability(std::vector<int>{kLeft, kLeft, kRight}), 0.15);
  EXPECT_DOUBLE_EQ(listen.probability(std::vector<int>{kRight, kRight, kRight}), 0.85);
  EXPECT_DOUBLE_EQ(listen.probability(std::vector<int>{kRight, kLeft, kRight}), 0.0);
  // Opening: tiger redrawn uniformly, observation uniform.
  EXPECT_DOUBLE_EQ(d.true_model[kOpenLeft].probability(std::vector<int>{kLeft, kRight, kLeft}),
                   0.25);
}

TEST(Tiger, ListenObservationFrequency) {
  const FactoredDomain d = make_tiger();
  bn::Rng rng(testing::seed(3));
  std::vector<int> v(3);
  int correct = 0;
  const int trials = 4000;
  for (int t = 0; t < trials; ++t) {
    v[0] = t % 2;
    (void)step(d, kListen, v, rng);
    EXPECT_EQ(v[1], v[0]);
    correct += v[2] == v[0];
  }
  // Binomial(4000, 0.85): sd = 22.6; 5 sd = 113.
  EXPECT_NEAR(correct, 0.85 * trials, 113);
}

TEST(Tiger, FactoredTigerShape) {
  const FactoredDomain d = make_factored_tiger();
  EXPECT_EQ(d.name, "factored-tiger");
  EXPECT_EQ(d.state_space.size(), 256);
  EXPECT_EQ(d.num_state_features(), 8);
  const auto& listen = d.true_structure[kListen];
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(std::vector<int>(listen.parents(i).begin(), listen.parents(i).end()),
              std::vector<int>{i});
  }
  EXPECT_EQ(std::vector<int>(listen.parents(8).begin(), listen.parents(8).end()),
            std::vector<int>{8});  // hear <- tiger'
  for (int j = 0; j < 9; ++j) EXPECT_TRUE(d.true_structure[kOpenLeft].parents(j).empty());
  // Uniform structure prior: each of the 8 next-state features with p = 1/2.
  EXPECT_EQ(d.proposal.edges[kListen].size(), 8u);
  EXPECT_TRUE(d.proposal.edges[kOpenLeft].empty());
  EXPECT_EQ(d.proposal.actions_with_candidates(), std::vector<int>{kListen});
  EXPECT_NEAR(d.structure_prior[kListen].log_prior(listen), 8 * std::log(0.5), 1e-12);
  EXPECT_TRUE(d.prior_structure[kListen].parents(8).empty());
  EXPECT_TRUE(d.learned[kListen][8]);
  for (int j = 0; j < 8; ++j) EXPECT_FALSE(d.learned[kListen][j]);
  // A structure that uses a state feature at time t for the observation is excluded.
  bn::TwoSliceStructure bad = listen;
  bad.set_parents(8, {0});
  EXPECT_EQ(d.structure_prior[kListen].log_prior(bad), -std::numeric_limits<double>::infinity());
}

TEST(Tiger, StartIsUniform) {
  const FactoredDomain d = make_factored_tiger({.k = 2});
  std::vector<int> s(3);
  EXPECT_DOUBLE_EQ(d.start.probability(std::vector<int>{1, 0, 1}), 0.125);
  bn::Rng rng(testing::seed(4));
  int right = 0;
  for (int i = 0; i < 2000; ++i) {
    sample_start(d, s, rng);
    right += s[0];
  }
  // Binomial(2000, 1/2): sd 22.4, 5 sd = 112.
  EXPECT_NEAR(right, 1000, 112);
}

TEST(Tiger, RejectsBadParameters) {
  EXPECT_THROW((void)make_tiger({.k = -1}), InvalidArgument);
  EXPECT_THROW((void)make_tiger({.listen_accuracy = 1.2}), InvalidArgument);
  EXPECT_THROW((void)make_tiger({.prior_total = -1.0}), InvalidArgument);
}

}  // namespace
}  // namespace fbrl::domains
