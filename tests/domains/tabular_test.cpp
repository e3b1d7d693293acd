#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "fbrl/bn/error.hpp"
#include "fbrl/domains/collision_avoidance.hpp"
#include "fbrl/domains/flat_pomdp.hpp"
#include "fbrl/domains/gridworld.hpp"
#include "fbrl/domains/tabular.hpp"
#include "fbrl/domains/tiger.hpp"

namespace fbrl::domains {
namespace {

TEST(TabularPrior, Tiger) {
  const FactoredDomain d = make_tiger();
  const TabularPrior p = make_tabular_prior(d);
  EXPECT_EQ(p.num_states, 2);
  EXPECT_EQ(p.num_observations, 2);
  EXPECT_EQ(p.num_actions, 3);
  // Listen: the tiger stays (known, 10^4); observation counts follow the tiger bit: C (p0, 1-p0).
  const auto listen_from_right = p.transition_row(1, tiger::kListen);
  EXPECT_EQ(p.transitions.columns(listen_from_right).size(), 1u);
  EXPECT_DOUBLE_EQ(p.transitions.at(listen_from_right, 1), 1e4);
  EXPECT_DOUBLE_EQ(p.observations.at(p.observation_row(tiger::kListen, 0), 0), 6.0);
  EXPECT_DOUBLE_EQ(p.observations.at(p.observation_row(tiger::kListen, 0), 1), 4.0);
  EXPECT_DOUBLE_EQ(p.observations.at(p.observation_row(tiger::kListen, 1), 1), 6.0);
  // Open: uniform reset and observation, known.
  EXPECT_DOUBLE_EQ(p.transitions.at(p.transition_row(0, tiger::kOpenLeft), 1), 5e3);
  EXPECT_DOUBLE_EQ(p.observations.at(p.observation_row(tiger::kOpenRight, 1), 0), 5e3);
  EXPECT_EQ(p.start, (std::vector<double>{0.5, 0.5}));
}

TEST(TabularPrior, FactoredTigerListenObservationPerFlatState) {
  const FactoredDomain d = make_factored_tiger();
  const TabularPrior p = make_tabular_prior(d);
  EXPECT_EQ(p.num_states, 256);
  for (std::int64_t s = 0; s < 256; ++s) {
    const int tiger_bit = static_cast<int>(s / 128);  // feature 0 is most significant
    const auto row = p.observation_row(tiger::kListen, s);
    EXPECT_DOUBLE_EQ(p.observations.at(row, tiger_bit), 6.0);
    EXPECT_DOUBLE_EQ(p.observations.at(row, 1 - tiger_bit), 4.0);
    EXPECT_DOUBLE_EQ(p.observations.row_total[static_cast<std::size_t>(row)], 10.0);
    // Listening keeps every feature.
    const auto t = p.transition_row(s, tiger::kListen);
    ASSERT_EQ(p.transitions.columns(t).size(), 1u);
    EXPECT_EQ(p.transitions.columns(t)[0], s);
  }
  // Opening resets all 8 features uniformly: 256 successors of 10^4 / 256.
  const auto open = p.transition_row(17, tiger::kOpenLeft);
  EXPECT_EQ(p.transitions.columns(open).size(), 256u);
  EXPECT_NEAR(p.transitions.row_total[static_cast<std::size_t>(open)], 1e4, 1e-8);
}

TEST(TabularPrior, CollisionAvoidanceRows) {
  const FactoredDomain d = make_collision_avoidance();
  const TabularPrior p = make_tabular_prior(d);
  const std::vector<int> s{4, 3, 3};
  const auto row = p.transition_row(d.state_space.encode(s), collision_avoidance::kUp);
  ASSERT_EQ(p.transitions.columns(row).size(), 3u);
  auto at = [&](int oy) {
    return p.transitions.at(row, d.state_space.encode(std::vector<int>{3, 4, oy}));
  };
  EXPECT_NEAR(at(3), 9.0, 1e-9);
  EXPECT_NEAR(at(2), 0.5, 1e-9);
  EXPECT_NEAR(at(4), 0.5, 1e-9);
  EXPECT_NEAR(p.transitions.row_total[static_cast<std::size_t>(row)], 10.0, 1e-9);
  // Observations are known: 10^4 x the noisy row, over 7 values.
  const auto orow = p.observation_row(collision_avoidance::kStay, d.state_space.encode(s));
  EXPECT_EQ(p.observations.columns(orow).size(), 7u);
  EXPECT_NEAR(p.observations.row_total[static_cast<std::size_t>(orow)], 1e4, 1e-6);
  EXPECT_NEAR(p.observations.at(orow, 3), 1e4 * obstacle_observation_row(3, 7)[3], 1e-6);
  const std::int64_t start = d.state_space.encode(std::vector<int>{6, 3, 3});
  EXPECT_DOUBLE_EQ(p.start[static_cast<std::size_t>(start)], 1.0);
}

TEST(TabularPrior, GridworldProductOfCoordinates) {
  const FactoredDomain d = make_gridworld();
  const TabularPrior p = make_tabular_prior(d);
  EXPECT_EQ(p.num_states, 150);
  EXPECT_EQ(p.num_observations, 150);
  // From the trap (3, 2) moving right: the prior says 0.95 (C = 10), the truth 0.15.
  const std::vector<int> s{3, 2, 4};
  const auto row = p.transition_row(d.state_space.encode(s), gridworld::kRight);
  EXPECT_NEAR(p.transitions.at(row, d.state_space.encode(std::vector<int>{4, 2, 4})), 9.5, 1e-9);
  EXPECT_NEAR(p.transitions.at(row, d.state_space.encode(s)), 0.5, 1e-9);
  const TabularPrior truth = make_tabular_truth(d);
  EXPECT_NEAR(truth.transitions.at(row, d.state_space.encode(std::vector<int>{4, 2, 4})), 0.15,
              1e-12);
  // Observation row of (x', y', goal') = (0, 1, 2): P(x_obs = 0 | 0) P(y_obs = 1 | 1) = 0.9 * 0.8.
  const auto orow =
      p.observation_row(gridworld::kUp, d.state_space.encode(std::vector<int>{0, 1, 2}));
  EXPECT_NEAR(p.observations.at(orow, d.observation_space.encode(std::vector<int>{0, 1, 2})),
              1e4 * 0.9 * 0.8, 1e-6);
  EXPECT_DOUBLE_EQ(p.observations.at(orow, d.observation_space.encode(std::vector<int>{0, 1, 3})),
                   0.0);
  EXPECT_NEAR(std::accumulate(p.start.begin(), p.start.end(), 0.0), 1.0, 1e-12);
}

TEST(TabularPrior, SparseRowsValidate) {
  SparseCounts t;
  t.num_columns = 3;
  const std::vector<std::int64_t> ok{0, 2};
  const std::vector<double> counts{1.0, 2.0};
  t.push_row(ok, counts);
  EXPECT_EQ(t.num_rows(), 1);
  EXPECT_DOUBLE_EQ(t.row_total[0], 3.0);
  EXPECT_DOUBLE_EQ(t.at(0, 1), 0.0);
  std::vector<double> dense(3, -1.0);
  t.scatter(0, dense);
  EXPECT_EQ(dense, (std::vector<double>{1.0, 0.0, 2.0}));
  std::vector<double> wrong(2);
  EXPECT_THROW(t.scatter(0, wrong), InvalidArgument);
  const std::vector<std::int64_t> unsorted{2, 0};
  EXPECT_THROW(t.push_row(unsorted, counts), InvalidArgument);
  EXPECT_THROW(make_tabular_prior(make_factored_tiger(), {.max_entries = 100}), InvalidArgument);
}

TEST(TabularPrior, FlatPomdpCountsAreTotalTimesTheMeanModel) {
  // Flat Tiger: 0 open-left, 1 open-right, 2 listen; states 0 tiger-left, 1 tiger-right.
  const FlatPomdp mean = flat_tiger({.listen_accuracy = 0.6});
  const TabularPrior p = make_tabular_prior(mean, 10.0);
  EXPECT_EQ(p.num_states, 2);
  EXPECT_EQ(p.num_actions, 3);
  EXPECT_EQ(p.num_observations, 2);
  ASSERT_EQ(p.transitions.num_rows(), 6);
  ASSERT_EQ(p.observations.num_rows(), 6);
  for (int s = 0; s < 2; ++s) {
    // Listening leaves the tiger where it is: one entry, the whole total.
    const auto stay = p.transition_row(s, 2);
    ASSERT_EQ(p.transitions.columns(stay).size(), 1u);
    EXPECT_DOUBLE_EQ(p.transitions.at(stay, s), 10.0);
    EXPECT_DOUBLE_EQ(p.transitions.row_total[static_cast<std::size_t>(stay)], 10.0);
    // Opening re-places the tiger uniformly.
    EXPECT_DOUBLE_EQ(p.transitions.at(p.transition_row(s, 0), 1 - s), 5.0);
    // Hearing the tiger's side: C (0.6, 0.4).
    EXPECT_NEAR(p.observations.at(p.observation_row(2, s), s), 6.0, 1e-12);
    EXPECT_NEAR(p.observations.at(p.observation_row(2, s), 1 - s), 4.0, 1e-12);
    EXPECT_NEAR(p.observations.at(p.observation_row(1, s), 0), 5.0, 1e-12);
  }
  EXPECT_EQ(p.start, (std::vector<double>{0.5, 0.5}));
  EXPECT_THROW((void)make_tabular_prior(mean, 0.0), InvalidArgument);
  EXPECT_THROW((void)make_tabular_prior(mean, std::nan("")), InvalidArgument);
}

}  // namespace
}  // namespace fbrl::domains
