// Split R-hat and the effective sample size: values worked out by hand on tiny arrays, the
// conventions where the formulas divide by zero, and their behaviour on iid and autocorrelated
// draws with fixed seeds.
#include "fbrl/inference/mcmc_diagnostics.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "exact_posterior.hpp"
#include "fbrl/bn/error.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/inference/reinvigoration.hpp"
#include "fbrl_test.hpp"

namespace fbrl::inference {
namespace {

// Two chains [1 2 3 4], [2 3 4 5]: half-chains [1 2] [3 4] [2 3] [4 5], means 1.5 3.5 2.5 4.5,
// grand mean 3. B = 2/3 (2.25 + 0.25 + 0.25 + 2.25) = 10/3, each s^2 = 1/2 so W = 1/2,
// var+ = 1/2 W + B/2 = 23/12, R-hat = sqrt(23/6).
// ESS: V_1 = (1 + 1 + 1 + 1) / 4 = 1, rho_1 = 1 - 1 / (2 var+) = 17/23, P_0 = 1 + 17/23 = 40/23
// (the only pair below h = 2), tau = -1 + 80/23 = 57/23, ESS = 8 / tau = 184/57.
TEST(McmcDiagnostics, HandComputedEvenLength) {
  const std::vector<double> x = {1, 2, 3, 4, 2, 3, 4, 5};
  ASSERT_TRUE(split_rhat(x, 2).has_value());
  EXPECT_NEAR(*split_rhat(x, 2), std::sqrt(23.0 / 6.0), 1e-12);
  EXPECT_NEAR(*effective_sample_size(x, 2), 184.0 / 57.0, 1e-12);
}

// Odd length drops the middle draw: chains [1 2 5 0 3], [4 4 1 2 0] give half-chains [1 2] [0 3]
// [4 4] [2 0], means 1.5 1.5 4 1, grand mean 2. B = 2/3 (0.25 + 0.25 + 4 + 1) = 11/3;
// s^2 = 1/2, 9/2, 0, 2 so W = 7/4; var+ = 7/8 + 11/6 = 65/24; R-hat = sqrt(65/42).
// ESS: V_1 = (1 + 9 + 0 + 4) / 4 = 7/2, rho_1 = 1 - (7/2) / (65/12) = 23/65, P_0 = 88/65,
// tau = 111/65, ESS = 8 * 65 / 111 = 520/111.
TEST(McmcDiagnostics, HandComputedOddLengthDropsTheMiddleDraw) {
  const std::vector<double> x = {1, 2, 5, 0, 3, 4, 4, 1, 2, 0};
  EXPECT_NEAR(*split_rhat(x, 2), std::sqrt(65.0 / 42.0), 1e-12);
  EXPECT_NEAR(*effective_sample_size(x, 2), 520.0 / 111.0, 1e-12);
}

// One chain [1 3 2 4 3 5]: halves [1 3 2], [4 3 5]; means 2 and 4, grand mean 3. B = 3 * 2 = 6;
// s^2 = 1 and 1, W = 1; var+ = 2/3 + 2 = 8/3; R-hat = sqrt(8/3): a trend within one chain shows.
TEST(McmcDiagnostics, OneChainIsSplitInTwo) {
  const std::vector<double> x = {1, 3, 2, 4, 3, 5};
  EXPECT_NEAR(*split_rhat(x, 1), std::sqrt(8.0 / 3.0), 1e-12);
}

TEST(McmcDiagnostics, Conventions) {
  // Fewer than 4 draws per chain: undefined.
  const std::vector<double> short_chains = {1, 2, 3, 4, 5, 6};
  EXPECT_FALSE(split_rhat(short_chains, 2).has_value());
  EXPECT_FALSE(effective_sample_size(short_chains, 2).has_value());
  // Every draw equal: R-hat 1, ESS = all draws.
  const std::vector<double> flat(12, 0.5);
  EXPECT_EQ(*split_rhat(flat, 3), 1.0);
  EXPECT_EQ(*effective_sample_size(flat, 3), 12.0);
  // Each chain constant at its own value: R-hat infinite, ESS about the number of half-chains
  // (rho_t = 1 at every lag: P_0 = 2, tau = 3, ESS = 8 / 3).
  const std::vector<double> stuck = {0, 0, 0, 0, 1, 1, 1, 1};
  EXPECT_EQ(*split_rhat(stuck, 2), std::numeric_limits<double>::infinity());
  EXPECT_NEAR(*effective_sample_size(stuck, 2), 8.0 / 3.0, 1e-12);
  // Bad input.
  EXPECT_THROW((void)split_rhat(flat, 0), InvalidArgument);
  EXPECT_THROW((void)split_rhat(flat, 5), InvalidArgument);
  const std::vector<double> nan_draw = {1, 2, std::nan(""), 4};
  EXPECT_THROW((void)effective_sample_size(nan_draw, 1), InvalidArgument);
}

// A standard normal draw (Box-Muller).
double normal(bn::Rng& rng) {
  const double u = 1.0 - rng.uniform();  // (0, 1]
  return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * M_PI * rng.uniform());
}

std::vector<double> ar1(int chains, int n, double phi, double shift_last, std::uint64_t seed) {
  bn::Rng rng(seed);
  std::vector<double> x;
  x.reserve(static_cast<std::size_t>(chains) * n);
  const double sd = std::sqrt(1.0 - phi * phi);  // stationary variance 1
  for (int c = 0; c < chains; ++c) {
    double v = normal(rng);
    for (int i = 0; i < n; ++i) {
      x.push_back(v + (c == chains - 1 ? shift_last : 0.0));
      v = phi * v + sd * normal(rng);
    }
  }
  return x;
}

// iid draws, 4 chains x 1000 (8 half-chains of 500). R-hat^2 = (h - 1)/h + B/(h W) with B/W ~
// chi2_7 / 7 (mean 1, sd 0.53), so R-hat - 1 ~ (B/W - 1) / (2h): |R-hat - 1| < 0.005 holds
// unless B/W > 6, far beyond chi2_7's 1e-4 quantile. ESS of iid draws estimates 4000; its
// relative error is of order sqrt(2 * lags kept / n) ~ 0.1, so [3000, 5000] is a loose bound.
TEST(McmcDiagnostics, IidDraws) {
  const auto x = ar1(4, 1000, 0.0, 0.0, 20261216);
  EXPECT_NEAR(*split_rhat(x, 4), 1.0, 0.005);
  const double ess = *effective_sample_size(x, 4);
  EXPECT_GT(ess, 3000.0);
  EXPECT_LT(ess, 5000.0);
}

// AR(1) with phi = 0.5 has integrated autocorrelation time (1 + phi) / (1 - phi) = 3, so the
// ESS of 4 x 2000 draws is about 8000 / 3 = 2667; the estimate's relative error is ~0.1, so
// [2000, 3300] is a loose bound.
TEST(McmcDiagnostics, AutocorrelatedDraws) {
  const auto x = ar1(4, 2000, 0.5, 0.0, 7);
  const double ess = *effective_sample_size(x, 4);
  EXPECT_GT(ess, 2000.0);
  EXPECT_LT(ess, 3300.0);
  EXPECT_NEAR(*split_rhat(x, 4), 1.0, 0.01);  // as above, with h W / var inflated by tau = 3
}

// One chain of four shifted by 2 standard deviations: B/W ~ h * (2^2 * 2/8 ...) is huge, so R-hat
// is far above the 1.01 rule of thumb (about sqrt(1 + 4 * 3/4 * 2/7) ~ 1.37 for large h).
TEST(McmcDiagnostics, ChainsInDifferentPlaces) {
  const auto x = ar1(4, 500, 0.0, 2.0, 11);
  EXPECT_GT(*split_rhat(x, 4), 1.2);
  EXPECT_LT(*effective_sample_size(x, 4), 1000.0);
}

// ---- The Reinvigorator's record ---------------------------------------------------------

// The tiny model of exact_posterior.hpp has three learned nodes with candidate parents: f1' of
// action 0 (candidate f0), o of action 0 (f0', f1') and o of action 1 (f0').
TEST(ReinvigorationDiagnostics, SharesTracesAndNoEffectOnTheDraws) {
  const auto model = std::make_shared<const BayesAdaptiveModel>(fbrl::testing::tiny_spec());
  const History h = fbrl::testing::tiny_history();
  bn::Rng rng(fbrl::testing::seed(61));
  const auto current = model->sample_prior_particles(20, PriorGraphs::sample, rng);
  ReinvigorationOptions options;
  options.chains = 3;
  options.num_particles = 40;  // 14, 13, 13 particles: 7 recorded iterations of 2 draws each
  options.burn_in = 5;
  options.draws_per_iteration = 2;
  bn::Rng r1(9), r2(9);
  const auto a = reinvigorate(*model, h, current, {}, options, r1);
  options.diagnostics = false;
  const auto b = reinvigorate(*model, h, current, {}, options, r2);
  ASSERT_EQ(a.status, ReinvigorationStatus::ok);
  // Recording changes no draw.
  EXPECT_EQ(r1, r2);
  ASSERT_EQ(a.particles.size(), b.particles.size());
  for (std::size_t i = 0; i < a.particles.size(); ++i) {
    for (int act = 0; act < 2; ++act) {
      EXPECT_EQ(a.particles[i].graph(act), b.particles[i].graph(act));
    }
  }
  EXPECT_TRUE(b.diagnostics.nodes.empty());
  EXPECT_FALSE(b.diagnostics.rhat_log_likelihood.has_value());

  const ReinvigorationDiagnostics& d = a.diagnostics;
  EXPECT_EQ(d.chains, 3);
  EXPECT_EQ(d.recorded_iterations, 7);
  EXPECT_EQ(d.history_episodes, 2);
  EXPECT_EQ(d.history_steps, 5);
  ASSERT_TRUE(d.rhat_log_likelihood.has_value());
  EXPECT_GE(*d.rhat_log_likelihood, 0.0);
  ASSERT_TRUE(d.ess_log_likelihood.has_value());
  EXPECT_GT(*d.ess_log_likelihood, 0.0);
  ASSERT_EQ(d.nodes.size(), 3u);
  EXPECT_EQ(d.nodes[0].name, "f1'");
  EXPECT_EQ(d.nodes[1].name, "o0");
  EXPECT_EQ(d.nodes[1].candidate_names, (std::vector<std::string>{"f0'", "f1'"}));
  EXPECT_EQ(d.nodes[2].action, 1);
  for (const NodeDiagnostics& node : d.nodes) {
    ASSERT_EQ(node.edge_share.size(), node.candidates.size());
    for (std::size_t k = 0; k < node.candidates.size(); ++k) {
      double with = 0.0;
      for (const auto& x : a.particles) {
        with += x.graph(node.action).has_edge(node.candidates[k], node.output) ? 1.0 : 0.0;
      }
      EXPECT_DOUBLE_EQ(node.edge_share[k], with / static_cast<double>(a.particles.size()));
    }
    double total = 0.0;
    for (std::size_t k = 0; k < node.parent_sets.size(); ++k) {
      // Every parent by name, required ones too; a candidate by its candidate name.
      const ParentSetShare& set = node.parent_sets[k];
      ASSERT_EQ(set.names.size(), set.parents.size());
      for (std::size_t q = 0; q < set.parents.size(); ++q) {
        EXPECT_FALSE(set.names[q].empty());
        const auto it = std::find(node.candidates.begin(), node.candidates.end(), set.parents[q]);
        if (it != node.candidates.end()) {
          EXPECT_EQ(set.names[q],
                    node.candidate_names[static_cast<std::size_t>(it - node.candidates.begin())]);
        }
      }
      total += node.parent_sets[k].share;
      if (k > 0) {
        EXPECT_LE(node.parent_sets[k].share, node.parent_sets[k - 1].share);
      }
    }
    EXPECT_NEAR(total, 1.0, 1e-12);
    EXPECT_TRUE(node.rhat_parent_set.has_value());
    EXPECT_TRUE(node.ess_parent_set.has_value());
  }
}

// Long chains on the tiny problem, which they mix (its exactness tests): 4 chains x 1000 recorded
// iterations, 4 graph moves per iteration. At stationarity R-hat^2 - 1 ~ (tau X - 1) / h with
// h = 500 half-chain draws, X ~ chi2_7 / 7 and the autocorrelation time tau = draws / ESS (the
// test checks ESS > 400, so tau < 10): R-hat < 1 + 10 * 3 / (2 * 500) = 1.03 unless X > 3, a
// chi2_7 tail of about 0.004. Chains that had not met would show B/W of order h instead.
TEST(ReinvigorationDiagnostics, MixedChainsHaveRhatNearOne) {
  const auto model = std::make_shared<const BayesAdaptiveModel>(fbrl::testing::tiny_spec());
  const History h = fbrl::testing::tiny_history();
  bn::Rng rng(fbrl::testing::seed(62));
  ReinvigorationOptions options;
  options.chains = 4;
  options.num_particles = 4000;
  options.burn_in = 20;
  options.gibbs.graph_moves_per_iteration = 4;
  options.draws_per_iteration = 1;
  options.start = ChainStart::prior_sample;
  const auto r = reinvigorate(*model, h, {}, {}, options, rng);
  ASSERT_EQ(r.status, ReinvigorationStatus::ok);
  EXPECT_EQ(r.diagnostics.recorded_iterations, 1000);
  EXPECT_GT(*r.diagnostics.ess_log_likelihood, 400.0);
  EXPECT_LT(*r.diagnostics.rhat_log_likelihood, 1.03);
  for (const auto& node : r.diagnostics.nodes) {
    EXPECT_GT(*node.ess_parent_set, 400.0) << node.name;
    EXPECT_LT(*node.rhat_parent_set, 1.03) << node.name << " ess " << *node.ess_parent_set;
  }
}

}  // namespace
}  // namespace fbrl::inference
