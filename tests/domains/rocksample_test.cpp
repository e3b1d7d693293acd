// RockSample: the layout, the true model against its definition (moves, sampling, leaving, the
// sensor), the prior (a learned sensor), and the PomdpX round trip.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/domains/pomdpx.hpp"
#include "fbrl/domains/rocksample.hpp"

namespace {

using fbrl::domains::FactoredDomain;
using fbrl::domains::make_rocksample;

constexpr int kNorth = 0, kEast = 2, kWest = 3, kSample = 4, kCheck0 = 5;

// A full node assignment [s, s', o] with s = (x, y, rocks..., distance 0).
std::vector<int> values_at(const FactoredDomain& d, int x, int y, const std::vector<int>& rocks) {
  std::vector<int> v(static_cast<std::size_t>(d.num_nodes()), 0);
  v[0] = x;
  v[1] = y;
  for (std::size_t i = 0; i < rocks.size(); ++i) v[2 + i] = rocks[i];
  return v;
}

// P(output j = value | s) under `action` for a node whose parents are all inputs.
double p_out(const FactoredDomain& d, int action, int j, const std::vector<int>& v, int value) {
  const auto& net = d.true_model[static_cast<std::size_t>(action)];
  return net.table(j).expected(net.structure().parent_config(j, v), value);
}

TEST(RockSample, ClassicLayoutAndSizes) {
  const FactoredDomain d = make_rocksample();
  EXPECT_EQ(d.name, "rocksample-7-8");
  EXPECT_EQ(d.num_actions, 13);
  EXPECT_EQ(d.action_names[kCheck0 + 7], "check-7");
  // x, y, 8 rocks, distance (4 buckets): 7 * 7 * 256 * 4 flat states, 12,544 reachable.
  EXPECT_EQ(d.num_state_features(), 11);
  EXPECT_EQ(d.state_space.size(), 7 * 7 * 256 * 4);
  const auto rocks = fbrl::domains::rocksample_layout(7, 8, 0);
  ASSERT_EQ(rocks.size(), 8U);
  EXPECT_EQ(rocks[0], (std::pair<int, int>{2, 0}));
  EXPECT_EQ(rocks[7], (std::pair<int, int>{1, 6}));
  // Other sizes: distinct cells, the same for the same seed.
  const auto a = fbrl::domains::rocksample_layout(5, 6, 3);
  EXPECT_EQ(a, fbrl::domains::rocksample_layout(5, 6, 3));
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) EXPECT_NE(a[i], a[j]);
  }
}

TEST(RockSample, EveryCptSumsToOne) {
  for (const auto& p : {fbrl::domains::RockSampleParams{},
                        fbrl::domains::RockSampleParams{.size = 4, .rocks = 3}}) {
    const FactoredDomain d = make_rocksample(p);
    for (int a = 0; a < d.num_actions; ++a) {
      EXPECT_NO_THROW(d.true_model[a].validate_probabilities(1e-12));
      EXPECT_NO_THROW(d.prior_model[a].validate_probabilities(1e-12));
    }
    EXPECT_NO_THROW(d.start.validate_probabilities(1e-12));
  }
}

TEST(RockSample, MovesSamplingAndLeaving) {
  const FactoredDomain d = make_rocksample();
  fbrl::bn::Rng rng(7);
  // Sampling good rock 0 at (2, 0): +10, and the rock turns bad; the other rocks stay.
  auto v = values_at(d, 2, 0, {1, 1, 0, 1, 0, 0, 0, 0});
  auto out = fbrl::domains::step(d, kSample, v, rng);
  EXPECT_DOUBLE_EQ(out.reward, 10.0);
  EXPECT_FALSE(out.terminal);
  EXPECT_EQ(v[11 + 2], 0);  // rock0' bad
  EXPECT_EQ(v[11 + 3], 1);  // rock1' still good
  EXPECT_EQ(v[11 + 0], 2);  // x' = x
  EXPECT_EQ(v[22], 0);      // sensor: none
  // Sampling it again (now bad): -10. Sampling an empty cell: 0, nothing changes.
  v = values_at(d, 2, 0, {0, 1, 0, 0, 0, 0, 0, 0});
  EXPECT_DOUBLE_EQ(fbrl::domains::step(d, kSample, v, rng).reward, -10.0);
  v = values_at(d, 1, 0, {1, 1, 1, 1, 1, 1, 1, 1});
  EXPECT_DOUBLE_EQ(fbrl::domains::step(d, kSample, v, rng).reward, 0.0);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(v[11 + 2 + i], 1);
  // Leaving by the east edge: +10 and the episode ends; east elsewhere moves.
  v = values_at(d, 6, 3, {});
  out = fbrl::domains::step(d, kEast, v, rng);
  EXPECT_DOUBLE_EQ(out.reward, 10.0);
  EXPECT_TRUE(out.terminal);
  v = values_at(d, 5, 3, {});
  out = fbrl::domains::step(d, kEast, v, rng);
  EXPECT_EQ(v[11], 6);
  EXPECT_FALSE(out.terminal);
  EXPECT_DOUBLE_EQ(out.reward, 0.0);
  // Walls: west at x = 0 and north at y = 6 do nothing.
  v = values_at(d, 0, 6, {});
  EXPECT_DOUBLE_EQ(p_out(d, kWest, 0, v, 0), 1.0);
  EXPECT_DOUBLE_EQ(p_out(d, kNorth, 1, v, 6), 1.0);
  // The start: (0, 3), each rock good with probability 1/2.
  std::vector<int> s(11, 0);
  s[1] = 3;
  s[2] = 1;
  EXPECT_DOUBLE_EQ(d.start.probability(s), 1.0 / 256.0);
}

TEST(RockSample, SensorAccuracyFallsWithTheDistanceBucket) {
  const FactoredDomain d = make_rocksample();
  const double dmax = 6.0 * std::sqrt(2.0);
  // Bucket b's accuracy: (1 + 2^(-mid_b / 20)) / 2 with mid_b = (b + 1/2) dmax / 4.
  for (int b = 0; b < 4; ++b) {
    const double expected = 0.5 * (1.0 + std::exp2(-(b + 0.5) * dmax / 4.0 / 20.0));
    EXPECT_DOUBLE_EQ(fbrl::domains::rocksample_accuracy(b, 7, 4, 20.0), expected);
  }
  EXPECT_EQ(fbrl::domains::rocksample_distance_bucket(0.0, 7, 4), 0);
  EXPECT_EQ(fbrl::domains::rocksample_distance_bucket(dmax, 7, 4), 3);
  EXPECT_EQ(fbrl::domains::rocksample_distance_bucket(dmax / 2.0, 7, 4), 2);
  // check-3 (rock 3 at (6, 3)) from (0, 3): distance 6 -> bucket floor(6 * 4 / dmax) = 2. The
  // distance node, then the sensor reading a good rock 3.
  fbrl::bn::Rng rng(3);
  auto v = values_at(d, 0, 3, {0, 0, 0, 1, 0, 0, 0, 0});
  const int check3 = kCheck0 + 3;
  EXPECT_DOUBLE_EQ(p_out(d, check3, 10, v, 2), 1.0);
  (void)fbrl::domains::step(d, check3, v, rng);
  EXPECT_EQ(v[11 + 10], 2);
  const auto& net = d.true_model[check3];
  const int config = net.structure().parent_config(11, v);
  EXPECT_DOUBLE_EQ(net.table(11).expected(config, 1),
                   fbrl::domains::rocksample_accuracy(2, 7, 4, 20.0));  // "good"
  EXPECT_DOUBLE_EQ(net.table(11).expected(config, 0), 0.0);             // never "none"
}

TEST(RockSample, ThePriorLearnsTheSensorOnly) {
  const FactoredDomain d = make_rocksample({.size = 5, .rocks = 3});
  const int sensor = d.observation_output(0);
  const int check1 = kCheck0 + 1;
  for (int a = 0; a < d.num_actions; ++a) {
    for (int j = 0; j < d.num_state_features() + 1; ++j) {
      EXPECT_EQ(d.learned[a][j], a >= kCheck0 && j == sensor) << a << " " << j;
    }
  }
  const auto& sp = d.structure_prior[check1];
  ASSERT_EQ(sp.candidates().size(), 1U);  // distance' -> sensor
  EXPECT_EQ(sp.candidates()[0].parent, d.next_state_node(5));
  EXPECT_EQ(sp.edge_probability(d.next_state_node(3), sensor), 1.0);  // rock1' required
  // The prior graph reads the sensor from rock1' alone, with accuracy 0.75 and 10 counts.
  const auto t =
      fbrl::domains::prior_table(d, check1, sensor, d.prior_structure[check1].parents(sensor));
  ASSERT_EQ(t.num_configs(), 2);
  EXPECT_DOUBLE_EQ(t.count(1, 1), 7.5);  // good rock, reads good
  EXPECT_DOUBLE_EQ(t.count(1, 2), 2.5);
  EXPECT_DOUBLE_EQ(t.count(0, 2), 7.5);
  EXPECT_DOUBLE_EQ(t.count(0, 0), 0.0);
}

TEST(RockSample, PomdpxRoundTrip) {
  const FactoredDomain d = make_rocksample({.size = 3, .rocks = 2, .distance_buckets = 2});
  const std::string text = fbrl::domains::pomdpx_string(d);
  fbrl::domains::PomdpxReadOptions options;
  options.horizon = d.horizon;
  const FactoredDomain back = fbrl::domains::read_pomdpx_string(text, "rs.pomdpx", options);
  ASSERT_EQ(back.num_actions, d.num_actions);
  for (int a = 0; a < d.num_actions; ++a) {
    SCOPED_TRACE(d.action_names[a]);
    EXPECT_TRUE(back.true_structure[a] == d.true_structure[a]);
    for (int j = 0; j < d.true_model[a].num_outputs(); ++j) {
      const auto& x = d.true_model[a].table(j);
      const auto& y = back.true_model[a].table(j);
      ASSERT_EQ(x.num_configs(), y.num_configs());
      for (int c = 0; c < x.num_configs(); ++c) {
        for (int v = 0; v < x.cardinality(); ++v)
          EXPECT_DOUBLE_EQ(x.expected(c, v), y.expected(c, v));
      }
    }
  }
  // Rewards and episode ends over every (s, a, s') with s' = s.
  std::vector<int> s(static_cast<std::size_t>(d.num_state_features()));
  int differences = 0;
  for (std::int64_t i = 0; i < d.state_space.size(); ++i) {
    d.state_space.decode(i, s);
    for (int a = 0; a < d.num_actions; ++a) {
      differences += d.reward(s, a, s) != back.reward(s, a, s);
      differences += d.terminal(s, a, s) != back.terminal(s, a, s);
    }
  }
  EXPECT_EQ(differences, 0);
  // RockSample(7, 8) is too large for the writer's (s, a, s') enumeration: a clear refusal.
  EXPECT_THROW((void)fbrl::domains::pomdpx_string(make_rocksample()), fbrl::InvalidArgument);
}

TEST(RockSample, RefusesBadParameters) {
  EXPECT_THROW((void)make_rocksample({.size = 1}), fbrl::InvalidArgument);
  EXPECT_THROW((void)make_rocksample({.size = 3, .rocks = 10}), fbrl::InvalidArgument);
  EXPECT_THROW((void)make_rocksample({.distance_buckets = 0}), fbrl::InvalidArgument);
  EXPECT_THROW((void)make_rocksample({.prior_accuracy = 1.5}), fbrl::InvalidArgument);
  EXPECT_THROW((void)make_rocksample({.half_efficiency_distance = 0.0}), fbrl::InvalidArgument);
}

}  // namespace
