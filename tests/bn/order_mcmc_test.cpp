// Order MCMC: the precomputed sums against a direct enumeration of orders and parent sets, edge
// posteriors of the chain against the exact order-modular posterior, the difference between the
// order-modular prior and a uniform prior over DAGs, and the sprinkler network, where single-edge
// structure MCMC gets stuck and order MCMC does not.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "fbrl/bn/bn.hpp"
#include "fbrl_test.hpp"
#include "learn_test_support.hpp"

namespace fbrl::bn {
namespace {

using testing::random_network;
using testing::sample_rows;

double log_sum_exp(const std::vector<double>& v) {
  double mx = -HUGE_VAL;
  for (double x : v) mx = std::max(mx, x);
  if (mx == -HUGE_VAL) return -HUGE_VAL;
  double s = 0.0;
  for (double x : v) s += std::exp(x - mx);
  return mx + std::log(s);
}

// The family term log(exp(score) rho) of c with parent mask `mask` over n static nodes, computed
// from BDScore::family and the prior's edge probabilities (independently of OrderScores).
double family_term(BDScore& score, const StructurePrior& prior, int n, int c, unsigned mask) {
  std::vector<int> ps;
  double lp = 0.0;
  for (int p = 0; p < n; ++p) {
    if (p == c) continue;
    const bool in = mask >> p & 1U;
    if (in) ps.push_back(p);
    const double q = prior.edge_probability(p, c);
    if ((q <= 0.0 && in) || (q >= 1.0 && !in)) return -HUGE_VAL;
    if (q > 0.0 && q < 1.0) lp += in ? std::log(q) : std::log1p(-q);
  }
  return score.family(c, ps) + lp;
}

struct ExactOrderPosterior {
  std::vector<double> edge;  // [parent * n + child]
  std::vector<std::vector<int>> orders;
  std::vector<double> log_order;                // log P(D, order), per order
  std::vector<std::vector<double>> edge_given;  // per order
};

// Enumerates the n! orders and, per order and node c, every parent set of at most
// min(k, prior.max_in_degree(c)) predecessors.
ExactOrderPosterior exact_order_posterior(BDScore& score, const StructurePrior& prior, int n,
                                          int k) {
  ExactOrderPosterior out;
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  do {
    std::vector<int> pos(n);
    for (int t = 0; t < n; ++t) pos[order[t]] = t;
    double log_w = 0.0;
    std::vector<double> edge(static_cast<std::size_t>(n) * n, 0.0);
    for (int c = 0; c < n; ++c) {
      unsigned pred = 0;
      for (int p = 0; p < n; ++p) {
        if (pos[p] < pos[c]) pred |= 1u << p;
      }
      std::vector<double> terms;
      std::vector<unsigned> sets;
      for (unsigned m = 0; m < (1u << n); ++m) {
        if ((m & ~pred) != 0 || __builtin_popcount(m) > std::min(k, prior.max_in_degree(c))) {
          continue;
        }
        terms.push_back(family_term(score, prior, n, c, m));
        sets.push_back(m);
      }
      const double node = log_sum_exp(terms);
      log_w += node;
      for (std::size_t i = 0; i < sets.size(); ++i) {
        if (terms[i] == -HUGE_VAL) continue;
        for (int p = 0; p < n; ++p) {
          if (sets[i] >> p & 1U)
            edge[static_cast<std::size_t>(p) * n + c] += std::exp(terms[i] - node);
        }
      }
    }
    out.orders.push_back(order);
    out.log_order.push_back(log_w);
    out.edge_given.push_back(edge);
  } while (std::next_permutation(order.begin(), order.end()));
  const double z = log_sum_exp(out.log_order);
  out.edge.assign(static_cast<std::size_t>(n) * n, 0.0);
  for (std::size_t o = 0; o < out.orders.size(); ++o) {
    const double w = std::exp(out.log_order[o] - z);
    for (std::size_t i = 0; i < out.edge.size(); ++i) out.edge[i] += w * out.edge_given[o][i];
  }
  return out;
}

TEST(OrderScores, MatchDirectEnumerationOfParentSets) {
  Rng rng(fbrl::testing::seed(181));
  const std::vector<int> cards{2, 3, 2, 2, 3};
  const Network truth = random_network({}, cards, 0.5, 3, 0.5, rng);
  const Dataset data = sample_rows(truth, 40, rng);
  BDScore score(data, PriorCounts::bdeu(1.0));
  StructurePrior prior(0, 5);
  prior.set_edge_probability(0, 3, 0.3);
  prior.forbid_edge(2, 4);
  prior.require_edge(1, 2);
  prior.set_max_in_degree(4, 1);  // a bound of one node only
  for (int k : {0, 1, 2, 4}) {
    const OrderScores scores(score, prior, k);
    EXPECT_EQ(scores.max_parents(), k);
    const auto exact = exact_order_posterior(score, prior, 5, k);
    ASSERT_EQ(exact.orders.size(), 120u);
    for (std::size_t o = 0; o < exact.orders.size(); ++o) {
      const double got = scores.log_order_score(exact.orders[o]);
      if (exact.log_order[o] == -HUGE_VAL) {
        EXPECT_EQ(got, -HUGE_VAL);
        continue;
      }
      ASSERT_NEAR(got, exact.log_order[o], 1e-9 * (1.0 + std::abs(got))) << "k " << k;
      const auto edge = scores.edge_posterior(exact.orders[o]);
      for (std::size_t i = 0; i < edge.size(); ++i) {
        ASSERT_NEAR(edge[i], exact.edge_given[o][i], 1e-12) << "k " << k << " edge " << i;
      }
      // The best DAG given the order is compatible with it and admitted by the prior.
      const TwoSliceStructure best = scores.best_dag(exact.orders[o]);
      EXPECT_TRUE(prior.admits(best));
    }
  }
}

TEST(OrderMcmc, EdgePosteriorsMatchExactOrderModularPosterior) {
  Rng rng(fbrl::testing::seed(182));
  const std::vector<int> cards{2, 3, 2, 2, 2};
  const Network truth = random_network({}, cards, 0.5, 2, 0.5, rng);
  const Dataset data = sample_rows(truth, 40, rng);
  BDScore score(data, PriorCounts::bdeu(1.0));
  StructurePrior prior(0, 5);
  prior.set_edge_probability(4, 0, 0.3);
  prior.forbid_edge(1, 3);
  const int k = 2;
  const auto exact = exact_order_posterior(score, prior, 5, k);
  // 20 batches of 3000 iterations continuing one chain. The batch means give each edge's Monte
  // Carlo standard error SE; require |estimate - exact| <= 5 SE + 0.005 (a 5-sigma band plus a
  // little for the error of SE itself) and SE <= 0.02, so a chain that mixes badly fails too.
  const int batches = 20;
  OrderMcmcOptions options;
  options.max_parents = k;
  options.burn_in = 500;
  options.iterations = 3000;
  std::vector<std::vector<double>> batch(batches);
  for (int b = 0; b < batches; ++b) {
    const OrderMcmcResult r = run_order_mcmc(score, prior, options, rng);
    batch[b] = r.edge_probability;
    options.start_order = r.last_order;
    options.burn_in = 0;
    EXPECT_GT(r.acceptance_rate(), 0.05);
    EXPECT_TRUE(prior.admits(r.best));
  }
  for (std::size_t i = 0; i < exact.edge.size(); ++i) {
    double mean = 0.0, sq = 0.0;
    for (const auto& b : batch) mean += b[i] / batches;
    for (const auto& b : batch) sq += (b[i] - mean) * (b[i] - mean);
    const double se = std::sqrt(sq / (batches - 1) / batches);
    EXPECT_LT(se, 0.02) << "edge " << i;
    EXPECT_NEAR(mean, exact.edge[i], 5 * se + 0.005) << "edge " << i;
  }
  EXPECT_EQ(exact.edge[1 * 5 + 3], 0.0);  // the forbidden edge
}

TEST(OrderMcmc, OrderModularPriorIsNotUniformOverDags) {
  // No data: the posterior is the prior. Uniform over the 25 DAGs on 3 nodes, P(0 -> 1) = 8/25
  // (16 DAGs join 0 and 1, half of them as 0 -> 1). Order-modular with edge probability 1/2:
  // P(0 before 1) = 1/2, then 0 is a parent of 1 with probability 1/2: P(0 -> 1) = 1/4.
  Dataset empty(FactoredSpace::from_cardinalities(std::vector<int>{2, 2, 2}));
  BDScore score(empty, PriorCounts::bdeu(1.0));
  StructurePrior prior(0, 3);
  const auto uniform = exact_edge_posterior(score, prior, TwoSliceStructure({}, {2, 2, 2}));
  EXPECT_NEAR(uniform[0 * 3 + 1], 8.0 / 25.0, 1e-12);
  const OrderScores scores(score, prior, 2);
  const auto exact = exact_order_posterior(score, prior, 3, 2);
  EXPECT_NEAR(exact.edge[0 * 3 + 1], 0.25, 1e-12);
  std::vector<int> order{0, 1, 2};
  const double first = scores.log_order_score(order);
  double mean = 0.0;
  do {
    mean += scores.edge_posterior(order)[0 * 3 + 1] / 6.0;  // orders are equally likely here
    EXPECT_NEAR(scores.log_order_score(order), first, 1e-12);
  } while (std::next_permutation(order.begin(), order.end()));
  EXPECT_NEAR(mean, 0.25, 1e-12);
}

TEST(OrderMcmc, SampledDagsFollowThePosteriorGivenTheOrder) {
  // Given an order the parent sets are independent; the frequency of each edge among sampled
  // DAGs estimates edge_posterior(order). 4000 draws: binomial SE <= 0.5/sqrt(4000) = 0.0079,
  // so a 5-SE band is 0.04.
  Rng rng(fbrl::testing::seed(183));
  const Network truth = random_network({}, {2, 2, 3, 2}, 0.6, 2, 0.5, rng);
  const Dataset data = sample_rows(truth, 20, rng);
  BDScore score(data, PriorCounts::k2());
  StructurePrior prior(0, 4);
  const OrderScores scores(score, prior, 2);
  const std::vector<int> order{2, 0, 3, 1};
  const auto exact = scores.edge_posterior(order);
  std::vector<double> freq(exact.size(), 0.0);
  const int draws = 4000;
  for (int i = 0; i < draws; ++i) {
    const TwoSliceStructure s = scores.sample_dag(order, rng);
    for (int c = 0; c < 4; ++c) {
      EXPECT_LE(s.parents(c).size(), 2u);
      for (int p : s.parents(c)) freq[static_cast<std::size_t>(p) * 4 + c] += 1.0 / draws;
    }
  }
  for (std::size_t i = 0; i < exact.size(); ++i) EXPECT_NEAR(freq[i], exact[i], 0.04) << i;
}

TEST(OrderMcmc, AsStructureResultKeepsEveryReportedField) {
  Rng rng(fbrl::testing::seed(185));
  const Network truth = random_network({}, {2, 2, 2}, 0.6, 2, 0.5, rng);
  const Dataset data = sample_rows(truth, 30, rng);
  BDScore score(data, PriorCounts::k2());
  StructurePrior prior(0, 3);
  OrderMcmcOptions o;
  o.max_parents = 2;
  o.iterations = 200;
  const OrderMcmcResult r = run_order_mcmc(score, prior, o, rng);
  ASSERT_GT(r.proposed, 0);
  const StructureMcmcResult s = as_structure_mcmc_result(r);
  EXPECT_EQ(s.edge_probability, r.edge_probability);
  EXPECT_EQ(s.num_outputs, r.num_outputs);
  ASSERT_EQ(s.best.num_outputs(), r.best.num_outputs());
  for (int c = 0; c < r.best.num_outputs(); ++c)
    EXPECT_TRUE(std::ranges::equal(s.best.parents(c), r.best.parents(c))) << c;
  EXPECT_EQ(s.best_log_posterior, r.best_log_posterior);
  EXPECT_EQ(s.proposed, r.proposed);
  EXPECT_EQ(s.accepted, r.accepted);
  EXPECT_EQ(s.samples, r.samples);
  EXPECT_EQ(s.acceptance_rate(), r.acceptance_rate());
  for (int p = 0; p < 3; ++p)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(s.edge(p, c), r.edge(p, c));
}

TEST(OrderMcmc, BadOptionsAreTypedErrors) {
  Rng rng(fbrl::testing::seed(184));
  const Network truth = random_network({}, {2, 2, 2}, 0.6, 2, 0.5, rng);
  const Dataset data = sample_rows(truth, 20, rng);
  BDScore score(data, PriorCounts::k2());
  StructurePrior prior(0, 3);
  OrderMcmcOptions o;
  o.max_parents = -1;
  EXPECT_THROW((void)run_order_mcmc(score, prior, o, rng), InvalidArgument);
  o.max_parents = 2;
  o.start_order = std::vector<int>{0, 0, 1};
  EXPECT_THROW((void)run_order_mcmc(score, prior, o, rng), InvalidArgument);
  StructurePrior cyclic(0, 3);
  cyclic.require_edge(0, 1);
  cyclic.require_edge(1, 0);
  o.start_order.reset();
  EXPECT_THROW((void)run_order_mcmc(score, cyclic, o, rng), InvalidArgument);
  StructurePrior required(0, 3);
  required.require_edge(2, 0);  // node 2 -> node 0: node 0 cannot come first
  o.start_order = std::vector<int>{0, 1, 2};
  EXPECT_THROW((void)run_order_mcmc(score, required, o, rng), InvalidArgument);
  o.start_order.reset();  // default start: a topological order of the required edges
  const auto r = run_order_mcmc(score, required, o, rng);
  EXPECT_TRUE(r.best.has_edge(2, 0));
  EXPECT_NEAR(r.edge(2, 0), 1.0, 1e-12);
}

// Sprinkler (cloudy -> sprinkler, cloudy -> rain, sprinkler -> wet_grass <- rain), 1000 rows
// drawn with a fixed seed, BDeu(1). Its equivalence class is the global optimum over all 543 DAGs.
// Both samplers get the same budget, 2000 iterations (200 of them burn-in), from seeds 1..6:
// order MCMC's best DAG is in the true class from every seed; single-edge structure MCMC misses it
// from at least one (on this data set, one of the six). With the command line's default 11000
// iterations the edge sampler reached the class from all six seeds on this network, so its
// failure here is one of mixing speed: it needs several edges changed at once to leave a mode.
TEST(OrderMcmc, SprinklerReachesTheTrueStructureFromEverySeedWhereEdgeMcmcDoesNot) {
  const BayesNet net = read_bif(std::string(FBRL_BN_TEST_DATA_DIR) + "/sprinkler.bif");
  Rng data_rng(1);  // fixed: the comparison below is about this data set
  Dataset data(net.space);
  std::vector<int> v(4);
  for (int i = 0; i < 1000; ++i) {
    net.network.sample_outputs(v, data_rng);
    data.add_row(v);
  }
  BDScore score(data, PriorCounts::bdeu(1.0));
  StructurePrior prior(0, 4);
  const TwoSliceStructure& truth = net.network.structure();
  const double true_score = score.total(truth);
  double best = -HUGE_VAL;
  (void)testing::for_each_dag(
      score, prior, 4, [&](const std::vector<unsigned>&, double x) { best = std::max(best, x); });
  ASSERT_NEAR(best - prior.log_prior(truth), true_score, 1e-9);
  int edge_reached = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    Rng edge_rng(seed);
    StructureMcmcOptions edge_options;
    edge_options.burn_in = 200;
    edge_options.iterations = 1800;
    const auto e = run_structure_mcmc(score, prior, TwoSliceStructure({}, {2, 2, 2, 2}),
                                      edge_options, edge_rng);
    if (markov_equivalent(e.best, truth)) ++edge_reached;
    Rng order_rng(seed);
    OrderMcmcOptions order_options;
    order_options.max_parents = 3;
    order_options.burn_in = 200;
    order_options.iterations = 1800;
    const auto o = run_order_mcmc(score, prior, order_options, order_rng);
    EXPECT_TRUE(markov_equivalent(o.best, truth)) << "seed " << seed;
    EXPECT_NEAR(score.total(o.best), true_score, 1e-9) << "seed " << seed;
    // The v-structure is certain under the posterior.
    EXPECT_GT(o.edge(1, 3), 0.99);
    EXPECT_GT(o.edge(2, 3), 0.99);
  }
  EXPECT_LT(edge_reached, 6) << "single-edge MCMC reached the true class from every seed";
  RecordProperty("edge_sampler_seeds_reaching_truth", edge_reached);
}

}  // namespace
}  // namespace fbrl::bn
