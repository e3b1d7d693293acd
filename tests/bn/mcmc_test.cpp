// Structure MCMC against the exact posterior over all 25 DAGs on 3 variables.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "fbrl/bn/bn.hpp"
#include "fbrl_test.hpp"

namespace fbrl::bn {
namespace {

Dataset chain_data(int rows, Rng& rng) {
  // 0 -> 1 -> 2, binary, noisy copies, so the posterior spreads over a few DAGs.
  TwoSliceStructure s({}, {2, 2, 2});
  s.set_parents(1, {0});
  s.set_parents(2, {1});
  Network net(s);
  std::vector<double> half{0.5, 0.5}, keep0{0.8, 0.2}, keep1{0.25, 0.75};
  net.table(0).set_row(0, half);
  for (int j = 1; j < 3; ++j) {
    net.table(j).set_row(0, keep0);
    net.table(j).set_row(1, keep1);
  }
  Dataset d(FactoredSpace::from_cardinalities(std::vector<int>{2, 2, 2}));
  std::vector<int> v(3);
  for (int i = 0; i < rows; ++i) {
    net.sample_outputs(v, rng);
    d.add_row(v);
  }
  return d;
}

TEST(StructureMcmc, EdgePosteriorsMatchExactEnumeration) {
  Rng rng(fbrl::testing::seed(31));
  const auto data = chain_data(30, rng);
  BDScore score(data, PriorCounts::bdeu(1.0));
  StructurePrior prior(0, 3);
  TwoSliceStructure empty({}, {2, 2, 2});
  std::int64_t count = 0;
  const auto exact = exact_edge_posterior(score, prior, empty, &count);
  ASSERT_EQ(count, 25);
  // Run the chain in 20 batches of equal length; the batch means give the Monte Carlo standard
  // error of each edge frequency. Require |mcmc - exact| <= 5 standard errors + 0.005 and the
  // standard errors themselves to be small (a chain that mixes poorly fails the second check).
  const int batches = 20;
  StructureMcmcOptions options;
  options.burn_in = 500;
  options.iterations = 2000;
  options.reverse_probability = 0.2;
  std::vector<std::vector<double>> batch(batches);
  TwoSliceStructure state = empty;
  double best = -HUGE_VAL;
  for (int b = 0; b < batches; ++b) {
    auto result = run_structure_mcmc(score, prior, state, options, rng);
    batch[b] = result.edge_probability;
    state = result.last;
    options.burn_in = 0;
    best = std::max(best, result.best_log_posterior);
    EXPECT_GT(result.acceptance_rate(), 0.05);
  }
  for (std::size_t k = 0; k < exact.size(); ++k) {
    double mean = 0.0, sq = 0.0;
    for (const auto& b : batch) mean += b[k] / batches;
    for (const auto& b : batch) sq += (b[k] - mean) * (b[k] - mean);
    const double se = std::sqrt(sq / (batches - 1) / batches);
    EXPECT_LT(se, 0.02) << "edge " << k;
    EXPECT_NEAR(mean, exact[k], 5 * se + 0.005) << "edge " << k;
  }
  // The best structure the chain saw is the MAP over the 25 DAGs.
  double map = -HUGE_VAL;
  for (std::uint64_t mask = 0; mask < 64; ++mask) {
    TwoSliceStructure s = empty;
    try {
      for (int c = 0; c < 3; ++c) {
        std::vector<int> ps;
        for (int p = 0; p < 3; ++p) {
          if (p != c && (mask >> (c * 3 + p) & 1U)) ps.push_back(p);
        }
        s.set_parents(c, ps);
      }
    } catch (const InvalidArgument&) {
      continue;
    }
    map = std::max(map, score.total(s) + prior.log_prior(s));
  }
  EXPECT_NEAR(best, map, 1e-9);
}

TEST(StructureMcmc, RejectsStartOutsidePrior) {
  Rng rng(fbrl::testing::seed(32));
  const auto data = chain_data(10, rng);
  BDScore score(data, PriorCounts::k2());
  StructurePrior prior(0, 3);
  prior.require_edge(0, 1);
  TwoSliceStructure empty({}, {2, 2, 2});
  EXPECT_THROW((void)run_structure_mcmc(score, prior, empty, {}, rng), InvalidArgument);
}

}  // namespace
}  // namespace fbrl::bn
