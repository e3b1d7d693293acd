// BD scores: hand-computed values, a direct evaluation of the Dirichlet-multinomial marginal
// likelihood, score equivalence of BDeu, prior policies and single-edge deltas.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "fbrl/bn/bn.hpp"
#include "fbrl_test.hpp"

namespace fbrl::bn {
namespace {

Dataset make_data(std::vector<int> cards, const std::vector<std::vector<int>>& rows) {
  Dataset d(FactoredSpace::from_cardinalities(cards));
  for (const auto& r : rows) d.add_row(r);
  return d;
}

// A random static network over `cards` with the given parent lists and Dirichlet(1) CPTs.
Network random_network(const std::vector<int>& cards, const std::vector<std::vector<int>>& parents,
                       Rng& rng) {
  TwoSliceStructure s({}, cards);
  for (std::size_t j = 0; j < parents.size(); ++j) s.set_parents(static_cast<int>(j), parents[j]);
  Network ones(s, 1.0);
  Network net(s);
  for (int j = 0; j < s.num_outputs(); ++j) ones.table(j).sample_dirichlet(rng, net.table(j));
  return net;
}

Dataset sample_data(const Network& net, int rows, Rng& rng) {
  const auto cards = net.structure().cardinalities();
  Dataset d(FactoredSpace::from_cardinalities(std::vector<int>(cards.begin(), cards.end())));
  std::vector<int> v(cards.size());
  for (int i = 0; i < rows; ++i) {
    net.sample_outputs(v, rng);
    d.add_row(v);
  }
  return d;
}

TEST(BDScore, HandComputedK2AndBDeu) {
  // One binary node, data 0, 0, 1. K2: Gamma(2)/Gamma(5) * Gamma(3) Gamma(2) = 1/12.
  const auto d = make_data({2}, {{0}, {0}, {1}});
  BDScore k2(d, PriorCounts::k2());
  TwoSliceStructure s({}, {2});
  EXPECT_NEAR(k2.total(s), std::log(1.0 / 12.0), 1e-12);
  // BDeu(1): a = 1/2 per cell: 1/2 * 3/4 * (1/2)/3 = 1/16 (sequential predictive).
  BDScore bdeu(d, PriorCounts::bdeu(1.0));
  EXPECT_NEAR(bdeu.total(s), std::log(1.0 / 16.0), 1e-12);
}

TEST(BDScore, HandComputedFamilyWithParent) {
  // Columns (Y, X); X has parent Y. Y=0: X counts (1,1) -> 1/6; Y=1: (0,2) -> 1/3. K2.
  const auto d = make_data({2, 2}, {{0, 0}, {0, 1}, {1, 1}, {1, 1}});
  BDScore k2(d, PriorCounts::k2());
  const std::vector<int> pa{0};
  EXPECT_NEAR(k2.family(1, pa), std::log(1.0 / 18.0), 1e-12);
  // Y alone: counts (2, 2): Gamma(2)/Gamma(6) * Gamma(3)^2 = 4/120.
  EXPECT_NEAR(k2.family(0, {}), std::log(4.0 / 120.0), 1e-12);
  TwoSliceStructure s({}, {2, 2});
  s.set_parents(1, {0});
  EXPECT_NEAR(k2.total(s), std::log(1.0 / 18.0) + std::log(4.0 / 120.0), 1e-12);
}

TEST(BDScore, ZeroPriorConventions) {
  CountTable prior(1, 3), counts(1, 3);
  std::vector<double> a{1.0, 0.0, 2.0}, n{2.0, 0.0, 1.0};
  prior.set_row(0, a);
  counts.set_row(0, n);
  // The zero cell contributes nothing: the score is that of a 2-valued node with a = (1, 2).
  const double expected = log_gamma(3.0) - log_gamma(6.0) + log_gamma(3.0) - log_gamma(1.0) +
                          log_gamma(3.0) - log_gamma(2.0);
  EXPECT_NEAR(bd_family_score(prior, counts), expected, 1e-12);
  counts.set(0, 1, 1.0);  // data where the prior says "impossible"
  EXPECT_EQ(bd_family_score(prior, counts), -HUGE_VAL);
  CountTable empty_prior(2, 2), empty_counts(2, 2);  // a whole row with a = 0 and N = 0
  EXPECT_EQ(bd_family_score(empty_prior, empty_counts), 0.0);
  EXPECT_EQ(log_gamma_ratio(0.0, 0.0), 0.0);
  EXPECT_FALSE(std::isnan(bd_family_score(prior, counts)));
}

// Direct numerical evaluation: integrate theta^N1 (1-theta)^N0 against a Beta(a1, a0) density,
// both integrals by composite Simpson's rule. The prior integrand t^0.7 (1-t)^1.3 is not smooth
// at the ends, so the error is O(h^1.7) ~ 5e-8 relative for h = 5e-5: we allow 1e-6.
double beta_binomial_marginal(double a1, double a0, int n1, int n0) {
  const int m = 20000;
  auto simpson = [&](double p, double q) {
    const double h = 1.0 / m;
    double sum = 0.0;
    for (int i = 0; i <= m; ++i) {
      const double t = i * h;
      const double f = std::pow(t, p) * std::pow(1.0 - t, q);
      sum += f * (i == 0 || i == m ? 1.0 : (i % 2 ? 4.0 : 2.0));
    }
    return sum * h / 3.0;
  };
  return simpson(a1 - 1 + n1, a0 - 1 + n0) / simpson(a1 - 1, a0 - 1);
}

TEST(BDScore, MatchesNumericalDirichletMultinomialIntegral) {
  // Prior a = (value 0: 2.3, value 1: 1.7) via a custom policy; data 5 zeros, 3 ones.
  std::vector<std::vector<int>> rows;
  for (int i = 0; i < 5; ++i) rows.push_back({0});
  for (int i = 0; i < 3; ++i) rows.push_back({1});
  const auto d = make_data({2}, rows);
  auto prior = PriorCounts::custom([](int, std::span<const int>, CountTable& out) {
    std::vector<double> a{2.3, 1.7};
    out.set_row(0, a);
  });
  BDScore score(d, prior);
  const double direct = beta_binomial_marginal(1.7, 2.3, 3, 5);
  EXPECT_NEAR(std::exp(score.family(0, {})), direct, 1e-6 * direct);
}

TEST(BDScore, MatchesSequentialPredictiveChainRule) {
  // P(D) = prod_i (a_ev + n_ev(before i)) / (a_e + n_e(before i)): a direct evaluation that uses no
  // log-gamma. A 3-valued node with a 2-valued and a 3-valued parent, non-uniform prior counts.
  Rng rng(fbrl::testing::seed(11));
  const std::vector<int> cards{2, 3, 3};
  auto net = random_network(cards, {{}, {}, {0, 1}}, rng);
  const auto d = sample_data(net, 60, rng);
  auto fill = [](int, std::span<const int>, CountTable& out) {
    for (int e = 0; e < out.num_configs(); ++e) {
      for (int v = 0; v < out.cardinality(); ++v) out.set(e, v, 0.25 + 0.5 * v + 0.1 * e);
    }
  };
  BDScore score(d, PriorCounts::custom(fill));
  const std::vector<int> pa{0, 1};
  CountTable counts(6, 3);
  fill(2, pa, counts);
  double log_p = 0.0;
  for (std::int64_t i = 0; i < d.num_rows(); ++i) {
    const auto r = d.row(i);
    const int e = r[0] * 3 + r[1];
    log_p += std::log(counts.count(e, r[2]) / counts.total(e));
    counts.add(e, r[2]);
  }
  EXPECT_NEAR(score.family(2, pa), log_p, 1e-9 * std::abs(log_p));
}

TEST(BDScore, UniformTableAgreesWithGeneralFormula) {
  Rng rng(fbrl::testing::seed(12));
  CountTable counts(8, 2);
  for (int e = 0; e < 8; ++e) {
    for (int v = 0; v < 2; ++v) counts.set(e, v, static_cast<double>(rng.below(50)));
  }
  counts.set(3, 1, 2.5);     // a fractional count
  counts.set(5, 0, 1000.0);  // above the table
  const double alpha = 1.0 / 16.0;
  UniformBDTable table(alpha, 2, 100);
  CountTable prior(8, 2, alpha);
  EXPECT_NEAR(table.score(counts), bd_family_score(prior, counts), 1e-9);
}

TEST(BDScore, BDeuIsScoreEquivalent) {
  Rng rng(fbrl::testing::seed(13));
  const std::vector<int> cards{2, 3, 2};
  auto net = random_network(cards, {{}, {0}, {1}}, rng);
  const auto d = sample_data(net, 200, rng);
  BDScore score(d, PriorCounts::bdeu(2.5));
  auto total = [&](std::vector<std::vector<int>> parents) {
    TwoSliceStructure s({}, cards);
    for (int j = 0; j < 3; ++j) s.set_parents(j, parents[j]);
    return score.total(s);
  };
  const double chain = total({{}, {0}, {1}});       // 0 -> 1 -> 2
  const double reversed = total({{1}, {2}, {}});    // 0 <- 1 <- 2
  const double fork = total({{1}, {}, {1}});        // 0 <- 1 -> 2
  const double collider = total({{}, {0, 2}, {}});  // 0 -> 1 <- 2: a different class
  EXPECT_NEAR(chain, reversed, 1e-9 * std::abs(chain));
  EXPECT_NEAR(chain, fork, 1e-9 * std::abs(chain));
  EXPECT_GT(std::abs(chain - collider), 1e-6);
  const double full1 = total({{}, {0}, {0, 1}});
  const double full2 = total({{1, 2}, {2}, {}});
  EXPECT_NEAR(full1, full2, 1e-9 * std::abs(full1));
}

TEST(BDScore, BDeFromUniformNetworkEqualsBDeu) {
  Rng rng(fbrl::testing::seed(14));
  const std::vector<int> cards{2, 3, 2, 2};
  auto net = random_network(cards, {{}, {0}, {0, 1}, {2}}, rng);
  const auto d = sample_data(net, 100, rng);
  TwoSliceStructure empty({}, cards);
  Network uniform(empty, 1.0);  // every variable uniform and independent
  BDScore bde(d, PriorCounts::bde(uniform, 3.0));
  BDScore bdeu(d, PriorCounts::bdeu(3.0));
  for (const auto& pa : std::vector<std::vector<int>>{{}, {0}, {0, 1}, {1, 3}}) {
    EXPECT_NEAR(bde.family(2, pa), bdeu.family(2, pa), 1e-9);
  }
  // BDe from a non-uniform prior network is score-equivalent as well.
  BDScore bde2(d, PriorCounts::bde(net, 5.0));
  auto total = [&](std::vector<std::vector<int>> parents) {
    TwoSliceStructure s({}, cards);
    for (int j = 0; j < 4; ++j) s.set_parents(j, parents[j]);
    return bde2.total(s);
  };
  EXPECT_NEAR(total({{}, {0}, {}, {}}), total({{1}, {}, {}, {}}), 1e-9);
}

TEST(BDScore, DeltaMatchesTotalDifference) {
  Rng rng(fbrl::testing::seed(15));
  const std::vector<int> cards{2, 2, 3, 2};
  auto net = random_network(cards, {{}, {0}, {1}, {1, 2}}, rng);
  const auto d = sample_data(net, 150, rng);
  BDScore score(d, PriorCounts::bdeu(1.0));
  TwoSliceStructure s({}, cards);
  s.set_parents(1, {0});
  s.set_parents(3, {2});
  const std::vector<EdgeEdit> edits{{EditKind::kAdd, 1, 2},
                                    {EditKind::kRemove, 0, 1},
                                    {EditKind::kReverse, 2, 3},
                                    {EditKind::kReverse, 0, 1}};
  for (const auto& e : edits) {
    TwoSliceStructure t = s;
    apply_edit(t, e);
    EXPECT_NEAR(score.delta(s, e), score.total(t) - score.total(s), 1e-9);
  }
  EXPECT_THROW((void)score.delta(s, EdgeEdit{EditKind::kRemove, 2, 0}), InvalidArgument);
  EXPECT_GT(score.cache_size(), 0u);
  // Uncached and cached agree.
  const std::vector<int> pa{1, 2};
  EXPECT_EQ(score.compute_family(3, pa), score.family(3, pa));
}

TEST(BDScore, CustomCallbackReceivesFamilyAndIndex) {
  const auto d = make_data({2, 3}, {{0, 1}, {1, 2}});
  std::vector<int> seen_index;
  IndexedPriorCountsFn per_network = [&](int index, int output, std::span<const int> parents,
                                         CountTable& out) {
    seen_index.push_back(index);
    EXPECT_EQ(output, 1);
    ASSERT_EQ(parents.size(), 1u);
    EXPECT_EQ(parents[0], 0);
    EXPECT_EQ(out.num_configs(), 2);
    EXPECT_EQ(out.cardinality(), 3);
    out.fill(1.0);
  };
  BDScore score(d, PriorCounts::custom(bind_index(per_network, 7)));
  const std::vector<int> pa{0};
  BDScore k2(d, PriorCounts::k2());
  EXPECT_NEAR(score.family(1, pa), k2.family(1, pa), 1e-12);
  EXPECT_EQ(seen_index, std::vector<int>{7});
}

TEST(BDScore, TwoSliceDataWithInputs) {
  // Columns: input a, outputs b, c. Output index 0 is node 1.
  const auto d = make_data({2, 2, 2}, {{0, 0, 1}, {1, 1, 1}, {1, 1, 0}});
  BDScore score(d, PriorCounts::k2(), 1);
  EXPECT_EQ(score.num_outputs(), 2);
  TwoSliceStructure s({2}, {2, 2});
  s.set_parents(0, {0});
  const double manual = score.family(0, std::vector<int>{0}) + score.family(1, {});
  EXPECT_NEAR(score.total(s), manual, 1e-12);
  TwoSliceStructure wrong({}, {2, 2, 2});
  EXPECT_THROW((void)score.total(wrong), InvalidArgument);
}

TEST(SufficientStatistics, CountsMatchManualTally) {
  Rng rng(fbrl::testing::seed(16));
  const std::vector<int> cards{3, 2, 4};
  Dataset d(FactoredSpace::from_cardinalities(cards));
  for (int i = 0; i < 300; ++i) {
    d.add_row(std::vector<int>{static_cast<int>(rng.below(3)), static_cast<int>(rng.below(2)),
                               static_cast<int>(rng.below(4))});
  }
  SufficientStatistics stats(d);
  const std::vector<int> pa{0, 2};
  const CountTable& t = stats.family(1, pa);
  ASSERT_EQ(t.num_configs(), 12);
  CountTable manual(12, 2);
  for (std::int64_t i = 0; i < d.num_rows(); ++i) {
    const auto r = d.row(i);
    manual.add(r[0] * 4 + r[2], r[1]);
  }
  EXPECT_EQ(t, manual);
  EXPECT_EQ(&stats.family(1, pa), &t);  // cached
  EXPECT_EQ(stats.cache_size(), 1u);
  EXPECT_THROW((void)stats.family(1, std::vector<int>{1}), InvalidArgument);
}

TEST(JointMarginal, MatchesEnumeration) {
  Rng rng(fbrl::testing::seed(17));
  const std::vector<int> cards{2, 3, 2, 2};
  auto net = random_network(cards, {{}, {0}, {0, 1}, {2}}, rng);
  const std::vector<int> query{3, 1};
  const auto m = joint_marginal(net, query);
  std::vector<double> brute(6, 0.0);
  const auto space = FactoredSpace::from_cardinalities(cards);
  std::vector<int> v(4);
  for (std::int64_t i = 0; i < space.size(); ++i) {
    space.decode(i, v);
    brute[v[3] * 3 + v[1]] += net.probability(v);
  }
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(m[i], brute[i], 1e-12);
}

}  // namespace
}  // namespace fbrl::bn
