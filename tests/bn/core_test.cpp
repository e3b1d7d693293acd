// Tests of the bn core: spaces, structures, count tables, networks, datasets.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "fbrl/bn/dataset.hpp"
#include "fbrl/bn/error.hpp"
#include "fbrl/bn/network.hpp"
#include "fbrl/bn/space.hpp"
#include "fbrl/bn/structure.hpp"
#include "fbrl/bn/table.hpp"
#include "fbrl_test.hpp"

namespace fbrl::bn {
namespace {

TEST(FactoredSpace, EncodeDecodeMixedRadixFirstMostSignificant) {
  const std::vector<int> cards{2, 3, 4};
  const auto space = FactoredSpace::from_cardinalities(cards);
  EXPECT_EQ(space.size(), 24);
  std::vector<int> v{1, 2, 3};
  EXPECT_EQ(space.encode(v), 1 * 12 + 2 * 4 + 3);
  std::vector<int> back(3);
  for (std::int64_t i = 0; i < space.size(); ++i) {
    space.decode(i, back);
    EXPECT_EQ(space.encode(back), i);
  }
  space.decode(5, back);
  EXPECT_EQ(back, (std::vector<int>{0, 1, 1}));
  EXPECT_EQ(space.index_of("x2"), 2);
  EXPECT_THROW((void)space.index_of("nope"), InvalidArgument);
}

TEST(FactoredSpace, ValidatesAndReportsOverflowOnlyOnSize) {
  EXPECT_THROW(FactoredSpace({Variable{"a", 0, {}}}), InvalidArgument);
  EXPECT_THROW(FactoredSpace({Variable{"a", 2, {}}, Variable{"a", 2, {}}}), InvalidArgument);
  EXPECT_THROW(FactoredSpace({Variable{"a", 2, {"x"}}}), InvalidArgument);
  std::vector<int> big(70, 4);
  const auto space = FactoredSpace::from_cardinalities(big);
  EXPECT_THROW((void)space.size(), InvalidArgument);
  EXPECT_EQ(FactoredSpace().size(), 1);
}

TEST(Variable, StateNamesAndIndices) {
  Variable v{"age", 3, {"0-3_days", "12+", "5-12"}};
  EXPECT_EQ(v.state_index("12+"), 1);
  EXPECT_EQ(v.state_name(0), "0-3_days");
  EXPECT_THROW((void)v.state_index("13"), InvalidArgument);
  Variable w{"n", 3, {}};
  EXPECT_EQ(w.state_index("2"), 2);
  EXPECT_EQ(w.state_name(1), "1");
  EXPECT_THROW((void)w.state_index("3"), InvalidArgument);
  EXPECT_THROW((void)w.state_index("1x"), InvalidArgument);
  EXPECT_THROW((void)w.state_name(3), InvalidArgument);
}

TEST(TwoSliceStructure, ParentsSortedStridesAndConfigs) {
  TwoSliceStructure s({2, 3}, {2, 4});
  EXPECT_EQ(s.num_nodes(), 4);
  s.set_parents(1, {2, 0, 1, 0});
  const std::vector<int> expected{0, 1, 2};
  EXPECT_TRUE(std::ranges::equal(s.parents(1), expected));
  EXPECT_EQ(s.num_parent_configs(1), 12);
  EXPECT_EQ(s.num_parent_configs(0), 1);
  const std::vector<int> strides{6, 2, 1};
  EXPECT_TRUE(std::ranges::equal(s.parent_strides(1), strides));
  const std::vector<int> values{1, 2, 1, 0};
  EXPECT_EQ(s.parent_config(1, values), 6 + 4 + 1);
  EXPECT_TRUE(s.has_edge(2, 1));
  EXPECT_FALSE(s.has_edge(3, 0));
  // output 0 (node 2) is a parent of output 1 (node 3): node 3 -> output 0 would close a cycle.
  EXPECT_TRUE(s.creates_cycle(3, 0));
  EXPECT_TRUE(s.creates_cycle(2, 0));
  EXPECT_FALSE(s.creates_cycle(0, 0));
  EXPECT_THROW(s.set_parents(0, {3}), InvalidArgument);
  EXPECT_THROW(s.set_parents(0, {2}), InvalidArgument);
  EXPECT_THROW(s.set_parents(0, {7}), InvalidArgument);
  EXPECT_TRUE(std::ranges::equal(s.parents(1), expected));  // unchanged after a failed edit
  const auto order = s.topological_order();
  ASSERT_EQ(order.size(), 2u);
  EXPECT_EQ(order[0], 0);
  EXPECT_EQ(order[1], 1);
}

TEST(TwoSliceStructure, StaticNetworkTopologicalOrder) {
  TwoSliceStructure s({}, {2, 2, 2, 2});
  s.set_parents(0, {2});
  s.set_parents(2, {3});
  s.set_parents(1, {0, 3});
  const auto order = s.topological_order();
  std::vector<int> pos(4);
  for (int i = 0; i < 4; ++i) pos[order[i]] = i;
  for (int j = 0; j < 4; ++j) {
    for (int p : s.parents(j)) EXPECT_LT(pos[p], pos[j]);
  }
  EXPECT_TRUE(s.creates_cycle(1, 3));
  EXPECT_FALSE(s.creates_cycle(3, 1));  // already an edge
  TwoSliceStructure t({}, {2, 2, 2, 2});
  EXPECT_FALSE(s == t);
  t.set_parents(0, {2});
  t.set_parents(2, {3});
  t.set_parents(1, {3, 0});
  EXPECT_TRUE(s == t);
}

TEST(CountTable, TotalsExpectedAndZeroCells) {
  CountTable t(2, 3);
  t.add(0, 0, 2.0);
  t.add(0, 2, 1.0);
  EXPECT_DOUBLE_EQ(t.total(0), 3.0);
  EXPECT_DOUBLE_EQ(t.expected(0, 0), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(t.expected(1, 1), 1.0 / 3.0);  // empty row is uniform
  EXPECT_EQ(t.log_expected(0, 1), -std::numeric_limits<double>::infinity());
  EXPECT_FALSE(std::isnan(t.log_expected(1, 1)));
  std::vector<double> row{0.5, 0.5, 0.0};
  t.set_row(1, row);
  EXPECT_DOUBLE_EQ(t.total(1), 1.0);
  std::vector<double> bad{-1.0, 0.0, 0.0};
  EXPECT_THROW(t.set_row(1, bad), InvalidArgument);
  Rng rng(fbrl::testing::seed(1));
  for (int i = 0; i < 1000; ++i) {
    EXPECT_NE(t.sample(0, rng), 1);
    EXPECT_NE(t.sample(1, rng), 2);
  }
}

TEST(CountTable, SampleFrequenciesMatchExpected) {
  CountTable t(1, 3);
  std::vector<double> row{1.0, 2.0, 7.0};
  t.set_row(0, row);
  Rng rng(fbrl::testing::seed(2));
  const int n = 20000;
  std::vector<int> hits(3);
  for (int i = 0; i < n; ++i) ++hits[t.sample(0, rng)];
  for (int v = 0; v < 3; ++v) {
    const double p = row[v] / 10.0;
    // 5 sigma of a binomial(n, p) count.
    EXPECT_NEAR(hits[v], n * p, 5.0 * std::sqrt(n * p * (1 - p)));
  }
}

// pick_cell against the early-exit scan it replaces, on rows with zero cells, for every u at
// and around each partial sum (the boundaries are where the two could disagree), for short rows
// (the branch-free scan) and long ones (the early exit); and the rounding fallback.
TEST(PickCell, MatchesTheEarlyExitScanOnEveryBoundary) {
  const auto reference = [](const std::vector<double>& row, double u) {
    double acc = 0.0;
    int last = 0;
    for (int v = 0; v < static_cast<int>(row.size()); ++v) {
      if (row[v] > 0.0) {
        acc += row[v];
        if (u < acc) return v;
        last = v;
      }
    }
    return last;
  };
  Rng rng(3);
  for (int length : {1, 2, 5, 16, 17, 40}) {
    for (int trial = 0; trial < 50; ++trial) {
      std::vector<double> row(static_cast<std::size_t>(length));
      for (double& c : row) c = rng.below(3) == 0 ? 0.0 : 0.1 + 9.9 * rng.uniform();
      std::vector<double> probes{0.0};
      double acc = 0.0;
      for (double c : row) {
        acc += c;
        probes.insert(probes.end(), {std::nextafter(acc, 0.0), acc, std::nextafter(acc, 1e300)});
      }
      for (double u : probes) {
        const int got = pick_cell(row.data(), length, u);
        ASSERT_EQ(got, reference(row, u)) << "length " << length << " u " << u;
        if (acc > 0.0) {
          EXPECT_GT(row[static_cast<std::size_t>(got)], 0.0);
        }
      }
    }
  }
  const std::vector<double> zeros(20, 0.0);
  EXPECT_EQ(pick_cell(zeros.data(), 5, 0.0), 0);
  EXPECT_EQ(pick_cell(zeros.data(), 20, 0.0), 0);
  const std::vector<double> tail{1.0, 2.0, 0.0, 0.0};
  EXPECT_EQ(pick_cell(tail.data(), 4, 3.0), 1);  // at the top: the last positive cell
}

TEST(CountTable, SampleDirichletKeepsZerosAndTinyAlphas) {
  CountTable t(3, 3);
  std::vector<double> r0{1.0, 0.0, 2.0}, r1{1e-300, 1e-300, 1e-300};
  t.set_row(0, r0);
  t.set_row(1, r1);  // row 2 all zero
  CountTable out;
  Rng rng(fbrl::testing::seed(3));
  for (int i = 0; i < 100; ++i) {
    t.sample_dirichlet(rng, out);
    EXPECT_EQ(out.count(0, 1), 0.0);
    for (int c = 0; c < 3; ++c) {
      double sum = 0;
      for (double p : out.row(c)) {
        EXPECT_FALSE(std::isnan(p));
        sum += p;
      }
      EXPECT_NEAR(sum, 1.0, 1e-12);
    }
  }
}

TEST(Network, SampleProbabilityAndCounts) {
  // input a (2), outputs b (2) with parent a, c (2) with parents b.
  TwoSliceStructure s({2}, {2, 2});
  s.set_parents(0, {0});
  s.set_parents(1, {1});
  Network net(s);
  std::vector<double> b0{0.9, 0.1}, b1{0.2, 0.8}, c0{0.7, 0.3}, c1{0.0, 1.0};
  net.table(0).set_row(0, b0);
  net.table(0).set_row(1, b1);
  net.table(1).set_row(0, c0);
  net.table(1).set_row(1, c1);
  net.validate_probabilities();
  std::vector<int> v{1, 0, 0};
  EXPECT_DOUBLE_EQ(net.probability(v), 0.2 * 0.7);
  EXPECT_NEAR(net.log_probability(v), std::log(0.2 * 0.7), 1e-12);
  v = {0, 1, 0};
  EXPECT_EQ(net.log_probability(v), -std::numeric_limits<double>::infinity());
  Rng rng(fbrl::testing::seed(4));
  const int n = 20000;
  int both = 0;
  for (int i = 0; i < n; ++i) {
    v = {1, 0, 0};
    net.sample_outputs(v, rng);
    if (v[1] == 1) {
      EXPECT_EQ(v[2], 1);
    }
    both += (v[1] == 1 && v[2] == 1);
  }
  const double p = 0.8;
  EXPECT_NEAR(both, n * p, 5.0 * std::sqrt(n * p * (1 - p)));  // 5 sigma binomial
  Network counts(s, 1.0);
  counts.add_counts(std::vector<int>{1, 1, 0});
  EXPECT_DOUBLE_EQ(counts.table(0).count(1, 1), 2.0);
  EXPECT_DOUBLE_EQ(counts.table(1).count(1, 0), 2.0);
  EXPECT_THROW(counts.validate_probabilities(), InvalidArgument);
}

TEST(Dataset, AddRowValidates) {
  const std::vector<int> cards{2, 3};
  Dataset d(FactoredSpace::from_cardinalities(cards));
  d.add_row(std::vector<int>{1, 2});
  d.add_row(std::vector<int>{0, 0});
  EXPECT_EQ(d.num_rows(), 2);
  EXPECT_EQ(d.row(0)[1], 2);
  EXPECT_THROW(d.add_row(std::vector<int>{1}), InvalidArgument);
  EXPECT_THROW(d.add_row(std::vector<int>{1, 3}), InvalidArgument);
}

}  // namespace
}  // namespace fbrl::bn
