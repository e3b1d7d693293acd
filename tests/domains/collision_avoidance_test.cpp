#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "fbrl/bn/error.hpp"
#include "fbrl/domains/collision_avoidance.hpp"
#include "fbrl_test.hpp"

namespace fbrl::domains {
namespace {

using collision_avoidance::kDown;
using collision_avoidance::kStay;
using collision_avoidance::kUp;

double phi(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

TEST(CollisionAvoidance, ObstacleTransitionsAtEdges) {
  EXPECT_EQ(obstacle_transition_row(3, 7, 0.5), (std::vector<double>{0, 0, 0.25, 0.5, 0.25, 0, 0}));
  EXPECT_EQ(obstacle_transition_row(6, 7, 0.5), (std::vector<double>{0, 0, 0, 0, 0, 0.25, 0.75}));
  EXPECT_EQ(obstacle_transition_row(0, 7, 0.5), (std::vector<double>{0.75, 0.25, 0, 0, 0, 0, 0}));
  // The prior's belief: 0.9 / 0.05 / 0.05, and 0.95 at the edges.
  const auto top = obstacle_transition_row(6, 7, 0.9);
  EXPECT_NEAR(top[6], 0.95, 1e-15);
  EXPECT_NEAR(top[5], 0.05, 1e-15);
  const auto bottom = obstacle_transition_row(0, 7, 0.9);
  EXPECT_NEAR(bottom[0], 0.95, 1e-15);
  EXPECT_NEAR(bottom[1], 0.05, 1e-15);
}

TEST(CollisionAvoidance, ObservationIncludesClampedMass) {
  const int H = 7;
  for (int y = 0; y < H; ++y) {
    const auto r = obstacle_observation_row(y, H);
    EXPECT_NEAR(std::accumulate(r.begin(), r.end(), 0.0), 1.0, 1e-14);
  }
  // Middle: P(round Z = 0) = Phi(0.5) - Phi(-0.5) = 0.3829...
  const auto mid = obstacle_observation_row(3, H);
  EXPECT_NEAR(mid[3], phi(0.5) - phi(-0.5), 1e-12);
  EXPECT_NEAR(mid[4], phi(1.5) - phi(0.5), 1e-12);
  EXPECT_NEAR(mid[6], 1.0 - phi(2.5), 1e-12);  // displacement >= 3 clamps to the top
  EXPECT_NEAR(mid[0], phi(-2.5), 1e-12);
  // At the bottom: value 0 gets every displacement <= 0: Phi(0.5) = 0.6915, not 0.3829.
  const auto bottom = obstacle_observation_row(0, H);
  EXPECT_NEAR(bottom[0], phi(0.5), 1e-12);
  EXPECT_NEAR(bottom[0], 0.691462461274013, 1e-12);
  EXPECT_NEAR(bottom[6], 1.0 - phi(5.5), 1e-12);
  const auto top = obstacle_observation_row(6, H);
  EXPECT_NEAR(top[6], phi(0.5), 1e-12);
}

TEST(CollisionAvoidance, DeterministicAgentAndStart) {
  const FactoredDomain d = make_collision_avoidance();
  EXPECT_EQ(d.state_space.size(), 7 * 7 * 7);
  EXPECT_EQ(d.horizon, 6);
  EXPECT_DOUBLE_EQ(d.reward_range, 1000.0);
  bn::Rng rng(testing::seed(2));
  std::vector<int> v(static_cast<std::size_t>(d.num_nodes()));
  sample_start(d, std::span<int>(v).first(3), rng);
  EXPECT_EQ(v[0], 6);
  EXPECT_EQ(v[1], 3);
  EXPECT_EQ(v[2], 3);
  (void)step(d, kUp, v, rng);
  EXPECT_EQ(v[3], 5);  // x' = x - 1
  EXPECT_EQ(v[4], 4);  // y' = y + 1
  v[0] = 3;
  v[1] = 0;
  (void)step(d, kDown, v, rng);
  EXPECT_EQ(v[3], 2);
  EXPECT_EQ(v[4], 0);  // clamped
}

TEST(CollisionAvoidance, RewardsAndTermination) {
  const FactoredDomain d = make_collision_avoidance();
  const std::vector<int> s{2, 3, 3};
  EXPECT_EQ(d.reward(s, kStay, std::vector<int>{1, 3, 3}), 0.0);
  EXPECT_EQ(d.reward(s, kUp, std::vector<int>{1, 4, 3}), -1.0);
  EXPECT_EQ(d.reward(s, kDown, std::vector<int>{1, 2, 3}), -1.0);
  EXPECT_FALSE(d.terminal(s, kStay, std::vector<int>{1, 3, 3}));  // column 1 has no obstacle
  const std::vector<int> s1{1, 3, 3};
  EXPECT_EQ(d.reward(s1, kUp, std::vector<int>{0, 4, 4}), -1000.0);
  EXPECT_TRUE(d.terminal(s1, kUp, std::vector<int>{0, 4, 4}));
  EXPECT_EQ(d.reward(s1, kUp, std::vector<int>{0, 4, 2}), -1.0);
  EXPECT_TRUE(d.terminal(s1, kUp, std::vector<int>{0, 4, 2}));  // x' = 0 ends the episode
}

TEST(CollisionAvoidance, StructureAndProposal) {
  const FactoredDomain d = make_collision_avoidance();
  for (int a = 0; a < 3; ++a) {
    const auto p = d.true_structure[a].parents(2);
    EXPECT_EQ(std::vector<int>(p.begin(), p.end()), std::vector<int>{2});
    EXPECT_EQ(d.proposal.edges[a], (std::vector<bn::Edge>{{0, 2}, {1, 2}}));
    EXPECT_TRUE(d.structure_prior[a].edge_probability(2, 2) == 1.0);
    EXPECT_TRUE(d.learned[a][2]);
    EXPECT_FALSE(d.learned[a][0] || d.learned[a][1] || d.learned[a][3]);
  }
  const FactoredDomain d2 = make_collision_avoidance({.width = 5, .height = 5, .num_obstacles = 2});
  EXPECT_EQ(d2.num_state_features(), 4);
  EXPECT_EQ(d2.num_observation_features(), 2);
  EXPECT_EQ(d2.proposal.edges[0],
            (std::vector<bn::Edge>{{0, 2}, {1, 2}, {3, 2}, {0, 3}, {1, 3}, {2, 3}}));
  const std::vector<int> s{2, 1, 3, 3};
  EXPECT_EQ(d2.reward(s, kDown, std::vector<int>{1, 0, 3, 0}), -1000.0);  // obstacle 1 in column 1
  EXPECT_FALSE(d2.terminal(s, kStay, std::vector<int>{1, 1, 3, 0}));
}

TEST(CollisionAvoidance, RejectsBadParameters) {
  EXPECT_THROW((void)make_collision_avoidance({.height = 6}), InvalidArgument);
  EXPECT_THROW((void)make_collision_avoidance({.width = 3, .num_obstacles = 3}), InvalidArgument);
  EXPECT_THROW((void)make_collision_avoidance({.observation_sd = 0.0}), InvalidArgument);
}

}  // namespace
}  // namespace fbrl::domains
