#include <gtest/gtest.h>

#include <numeric>

#include "fbrl/bn/error.hpp"
#include "fbrl/domains/gridworld.hpp"
#include "fbrl_test.hpp"

namespace fbrl::domains {
namespace {

using Cells = std::vector<Cell>;

TEST(Gridworld, GoalCandidates) {
  EXPECT_EQ(gridworld_goals(3), (Cells{{1, 2}, {2, 1}, {2, 2}}));
  EXPECT_EQ(gridworld_goals(5), (Cells{{2, 4}, {4, 2}, {3, 4}, {4, 3}, {4, 4}, {3, 3}}));
  EXPECT_EQ(
      gridworld_goals(7),
      (Cells{{3, 6}, {6, 3}, {4, 6}, {6, 4}, {5, 6}, {6, 5}, {6, 6}, {5, 5}, {4, 5}, {5, 4}}));
}

TEST(Gridworld, Traps) {
  EXPECT_EQ(gridworld_traps(3), (Cells{{1, 1}}));
  EXPECT_EQ(gridworld_traps(5), (Cells{{3, 2}, {2, 3}}));
  EXPECT_EQ(gridworld_traps(7), (Cells{{1, 1}, {5, 3}, {3, 5}, {4, 4}}));
  EXPECT_THROW((void)gridworld_traps(2), InvalidArgument);
}

TEST(Gridworld, ObservationProbabilitiesN5) {
  const auto r0 = gridworld_observation_row(0, 5);
  EXPECT_DOUBLE_EQ(r0[0], 0.9);
  EXPECT_DOUBLE_EQ(r0[1], 0.05);
  EXPECT_DOUBLE_EQ(r0[2], 0.025);
  const auto r1 = gridworld_observation_row(1, 5);
  EXPECT_DOUBLE_EQ(r1[1], 0.8);
  EXPECT_DOUBLE_EQ(r1[0], 0.1);
  for (int n : {3, 4, 5, 7, 9}) {
    for (int pos = 0; pos < n; ++pos) {
      const auto r = gridworld_observation_row(pos, n);
      EXPECT_NEAR(std::accumulate(r.begin(), r.end(), 0.0), 1.0, 1e-12) << n << " " << pos;
    }
  }
  // The middle of a 5-grid: 0.8 on the cell, 0.05 either side, 0.025 two away, + the tail
  // P(3) / 2 + P(4) / 2 clamped into each edge: 0.025 + 0.0125 + 0.0125.
  const auto r2 = gridworld_observation_row(2, 5);
  EXPECT_DOUBLE_EQ(r2[2], 0.8);
  EXPECT_DOUBLE_EQ(r2[1], 0.05);
  EXPECT_DOUBLE_EQ(r2[0], 0.05);
}

TEST(Gridworld, SizesAndStart) {
  const FactoredDomain d5 = make_gridworld();
  EXPECT_EQ(d5.state_space.size(), 150);
  EXPECT_EQ(d5.num_actions, 4);
  EXPECT_EQ(make_gridworld({.size = 7}).state_space.size(), 490);
  bn::Rng rng(testing::seed(1));
  std::vector<int> s(3);
  std::vector<int> goal_hits(6, 0);
  for (int i = 0; i < 600; ++i) {
    sample_start(d5, s, rng);
    EXPECT_EQ(s[0], 0);
    EXPECT_EQ(s[1], 0);
    ++goal_hits[s[2]];
  }
  // Uniform over 6 goals: each count ~ Binomial(600, 1/6), mean 100, sd 9.1; 5 sd = 46.
  for (int c : goal_hits) EXPECT_NEAR(c, 100, 46);
}

TEST(Gridworld, TransitionsAndTraps) {
  const FactoredDomain d = make_gridworld();
  // values = [x, y, goal, x', y', goal', x_obs, y_obs, goal_obs]
  auto prob = [&](int a, int x, int y, int x2, int y2) {
    std::vector<int> v{x, y, 0, x2, y2, 0, 0, 0, 0};
    const auto& net = d.true_model[a];
    return net.table(0).expected(net.structure().parent_config(0, v), x2) *
           net.table(1).expected(net.structure().parent_config(1, v), y2);
  };
  using namespace gridworld;
  EXPECT_NEAR(prob(kUp, 0, 0, 0, 1), 0.95, 1e-12);
  EXPECT_NEAR(prob(kUp, 0, 0, 0, 0), 0.05, 1e-12);
  EXPECT_NEAR(prob(kRight, 3, 2, 4, 2), 0.15, 1e-12);  // (3, 2) is a trap
  EXPECT_NEAR(prob(kRight, 3, 2, 3, 2), 0.85, 1e-12);
  EXPECT_NEAR(prob(kLeft, 2, 3, 1, 3), 0.15, 1e-12);  // (2, 3) is a trap
  EXPECT_NEAR(prob(kDown, 0, 0, 0, 0), 1.0, 1e-12);   // clamped
  EXPECT_NEAR(prob(kLeft, 0, 4, 0, 4), 1.0, 1e-12);
  EXPECT_NEAR(prob(kDown, 1, 1, 1, 0), 0.95, 1e-12);
}

TEST(Gridworld, RewardOnGoalInS) {
  const FactoredDomain d = make_gridworld();
  // goal 5 is (3, 3).
  const std::vector<int> at{3, 3, 5}, off{3, 2, 5}, next{3, 4, 5};
  EXPECT_EQ(d.reward(at, gridworld::kUp, next), 1.0);
  EXPECT_TRUE(d.terminal(at, gridworld::kUp, next));
  // Arriving is not enough: the reward comes with the next action.
  EXPECT_EQ(d.reward(off, gridworld::kUp, at), 0.0);
  EXPECT_FALSE(d.terminal(off, gridworld::kUp, at));
}

TEST(Gridworld, StructureAndPriorDescription) {
  const FactoredDomain d = make_gridworld();
  for (int a = 0; a < 4; ++a) {
    const auto& st = d.true_structure[a];
    EXPECT_EQ(std::vector<int>(st.parents(0).begin(), st.parents(0).end()),
              (std::vector<int>{0, 1}));
    EXPECT_EQ(std::vector<int>(st.parents(1).begin(), st.parents(1).end()),
              (std::vector<int>{0, 1}));
    EXPECT_EQ(d.proposal.edges[a], (std::vector<bn::Edge>{{2, 0}, {2, 1}}));
    EXPECT_TRUE(d.learned[a][0] && d.learned[a][1]);
    for (int j = 2; j < 6; ++j) EXPECT_FALSE(d.learned[a][j]);
    EXPECT_TRUE(d.prior_structure[a] == d.true_structure[a]);  // required = true here
    EXPECT_NEAR(d.structure_prior[a].log_prior(d.true_structure[a]), 2 * std::log(0.5), 1e-12);
  }
  EXPECT_DOUBLE_EQ(d.reward_range, 1.0);
}

TEST(Gridworld, RejectsBadParameters) {
  EXPECT_THROW((void)make_gridworld({.size = 2}), InvalidArgument);
  EXPECT_THROW((void)make_gridworld({.success = 1.5}), InvalidArgument);
  EXPECT_THROW((void)make_gridworld({.prior_total = 0.0}), InvalidArgument);
}

}  // namespace
}  // namespace fbrl::domains
