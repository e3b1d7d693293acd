// Prior counts for a few parent sets, checked by hand against the domain definitions
// (docs/domains.md).
#include <gtest/gtest.h>

#include "fbrl/bn/error.hpp"
#include "fbrl/domains/collision_avoidance.hpp"
#include "fbrl/domains/gridworld.hpp"
#include "fbrl/domains/tiger.hpp"

namespace fbrl::domains {
namespace {

void expect_row(const bn::CountTable& t, int config, std::vector<double> expected,
                double tol = 1e-9) {
  ASSERT_EQ(t.cardinality(), static_cast<int>(expected.size()));
  for (int v = 0; v < t.cardinality(); ++v) {
    EXPECT_NEAR(t.count(config, v), expected[v], tol) << "config " << config << " value " << v;
  }
}

TEST(PriorCounts, FactoredTigerHear) {
  const FactoredDomain d = make_factored_tiger();  // n = 8: tiger' is node 8, hear is output 8
  const int hear = 8;
  // Parents {tiger'}: C (p0, 1 - p0) toward the tiger.
  const std::vector<int> tiger_only{8};
  const auto t1 = prior_table(d, tiger::kListen, hear, tiger_only);
  ASSERT_EQ(t1.num_configs(), 2);
  expect_row(t1, 0, {6.0, 4.0});
  expect_row(t1, 1, {4.0, 6.0});
  // Parents {tiger', f3'}: the same row for each value of the irrelevant feature.
  const std::vector<int> with_f3{8, 11};
  const auto t2 = prior_table(d, tiger::kListen, hear, with_f3);
  ASSERT_EQ(t2.num_configs(), 4);
  expect_row(t2, 0, {6.0, 4.0});  // tiger' = 0, f3' = 0
  expect_row(t2, 1, {6.0, 4.0});  // tiger' = 0, f3' = 1
  expect_row(t2, 2, {4.0, 6.0});
  expect_row(t2, 3, {4.0, 6.0});
  // Parents without the tiger: C (0.5, 0.5) in every configuration.
  const std::vector<int> no_tiger{9, 14};
  const auto t3 = prior_table(d, tiger::kListen, hear, no_tiger);
  ASSERT_EQ(t3.num_configs(), 4);
  for (int c = 0; c < 4; ++c) expect_row(t3, c, {5.0, 5.0});
  const auto t4 = prior_table(d, tiger::kListen, hear, {});
  ASSERT_EQ(t4.num_configs(), 1);
  expect_row(t4, 0, {5.0, 5.0});
  // Configurable p0 and C (the BA-POMCP literature's 0.625 with C = 8).
  const FactoredDomain d2 =
      make_factored_tiger({.k = 7, .prior_correct = 0.625, .prior_total = 8.0});
  expect_row(prior_table(d2, tiger::kListen, hear, tiger_only), 1, {3.0, 5.0});
  // Known nodes: 10^4 x the truth (identity under listen, uniform under open).
  const std::vector<int> self{0};
  expect_row(prior_table(d, tiger::kListen, 0, self), 1, {0.0, 1e4});
  expect_row(prior_table(d, tiger::kOpenLeft, hear, {}), 0, {5e3, 5e3});
}

// The structure prior of hear | listen: every feature an independent candidate, with the
// paper's probability 1/2 unless set; probabilities outside (0, 1) are refused.
TEST(PriorCounts, FactoredTigerEdgeProbability) {
  const int n = 8, hear = n;  // node ids: next-state features n..2n-1; hear is output n
  const FactoredDomain paper = make_factored_tiger();
  const FactoredDomain sparse = make_factored_tiger({.k = 7, .edge_probability = 0.1});
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(paper.structure_prior[tiger::kListen].edge_probability(n + i, hear), 0.5);
    EXPECT_EQ(sparse.structure_prior[tiger::kListen].edge_probability(n + i, hear), 0.1);
  }
  EXPECT_EQ(sparse.structure_prior[tiger::kOpenLeft].edge_probability(n, hear), 0.0);
  EXPECT_THROW((void)make_factored_tiger({.k = 7, .edge_probability = 1.0}), InvalidArgument);
  EXPECT_THROW((void)make_tiger({.edge_probability = 0.0}), InvalidArgument);
}

TEST(PriorCounts, CollisionAvoidanceObstacle) {
  const FactoredDomain d = make_collision_avoidance();  // x, y, obstacle_y: output 2
  const std::vector<int> own{2};
  const auto t = prior_table(d, collision_avoidance::kStay, 2, own);
  ASSERT_EQ(t.num_configs(), 7);
  expect_row(t, 3, {0, 0, 0.5, 9.0, 0.5, 0, 0});
  expect_row(t, 0, {9.5, 0.5, 0, 0, 0, 0, 0});  // bottom edge: stay 0.95
  expect_row(t, 6, {0, 0, 0, 0, 0, 0.5, 9.5});  // top edge
  // Without obstacle_y: uniform C / H.
  const std::vector<int> only_x{0};
  const auto u = prior_table(d, collision_avoidance::kUp, 2, only_x);
  ASSERT_EQ(u.num_configs(), 7);
  for (int c = 0; c < 7; ++c) expect_row(u, c, std::vector<double>(7, 10.0 / 7.0));
  // With obstacle_y and y: the own-row replicated over y (config = obstacle_y + 7 y... y is the
  // more significant parent, node 1 < node 2).
  const std::vector<int> y_and_own{1, 2};
  const auto r = prior_table(d, collision_avoidance::kDown, 2, y_and_own);
  ASSERT_EQ(r.num_configs(), 49);
  expect_row(r, 5 * 7 + 3, {0, 0, 0.5, 9.0, 0.5, 0, 0});
  // Known x' row: 10^4 on x - 1.
  const std::vector<int> x{0};
  expect_row(prior_table(d, collision_avoidance::kStay, 0, x), 4, {0, 0, 0, 1e4, 0, 0, 0});
}

TEST(PriorCounts, GridworldCoordinates) {
  const FactoredDomain d = make_gridworld();  // x, y, goal (6): x' output 0, y' output 1
  const std::vector<int> xy{0, 1};
  const auto t = prior_table(d, gridworld::kRight, 0, xy);
  ASSERT_EQ(t.num_configs(), 25);
  // (x, y) = (3, 2) is a trap, but the prior does not know: 0.95 success everywhere.
  expect_row(t, 3 * 5 + 2, {0, 0, 0, 0.5, 9.5});
  expect_row(t, 4 * 5 + 0, {0, 0, 0, 0, 10.0});  // at the right edge the move is a stay
  // y' under right: stays, all mass on y.
  expect_row(prior_table(d, gridworld::kRight, 1, xy), 3 * 5 + 2, {0, 0, 10.0, 0, 0});
  // With the goal as a parent: the same row for every goal.
  const std::vector<int> xyg{0, 1, 2};
  const auto g = prior_table(d, gridworld::kUp, 1, xyg);
  ASSERT_EQ(g.num_configs(), 150);
  for (int goal = 0; goal < 6; ++goal) expect_row(g, (1 * 5 + 1) * 6 + goal, {0, 0.5, 9.5, 0, 0});
  // Without y (forbidden by the structure prior, still defined): y' under up averaged over y.
  const std::vector<int> only_x{0};
  expect_row(prior_table(d, gridworld::kUp, 1, only_x), 0, {0.1, 2.0, 2.0, 2.0, 3.9});
  // Known observation: 10^4 x the localizer row of x' = 0.
  const std::vector<int> x_next{3};
  expect_row(prior_table(d, gridworld::kUp, 3, x_next), 0, {9000, 500, 250, 125, 125});
}

TEST(PriorCounts, RejectsBadParentSets) {
  const FactoredDomain d = make_tiger();
  const std::vector<int> unsorted{1, 0};
  EXPECT_THROW((void)prior_table(d, tiger::kListen, 1, unsorted), InvalidArgument);
  const std::vector<int> self{2};
  EXPECT_THROW((void)prior_table(d, tiger::kListen, 1, self), InvalidArgument);
  const std::vector<int> out_of_range{7};
  EXPECT_THROW((void)prior_table(d, tiger::kListen, 1, out_of_range), InvalidArgument);
  EXPECT_THROW((void)prior_table(d, 5, 1, {}), InvalidArgument);
}

TEST(PriorCounts, PriorNetworkForAGraph) {
  const FactoredDomain d = make_factored_tiger({.k = 2});
  bn::TwoSliceStructure g = d.prior_structure[tiger::kListen];
  g.set_parents(3, {3, 5});  // hear <- tiger', f2'
  const bn::Network net = prior_network(d, tiger::kListen, g);
  EXPECT_EQ(net.table(3).num_configs(), 4);
  EXPECT_DOUBLE_EQ(net.table(3).count(2, 1), 6.0);
  EXPECT_DOUBLE_EQ(net.table(0).total(0), 1e4);
}

}  // namespace
}  // namespace fbrl::domains
