// The exact parent-set posterior of a Factored Tiger-like node against brute-force enumeration of
// every state sequence (exact_posterior.hpp), its refusals, and the long-history figure.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "exact_posterior.hpp"
#include "fbrl/bn/error.hpp"
#include "fbrl/inference/exact_posterior.hpp"
#include "fbrl/inference/gibbs_chain.hpp"
#include "fbrl_test.hpp"

namespace fbrl::inference {
namespace {

// A Tiger-like model with n binary hidden features (feature 0 the "tiger"), one binary
// observation `hear` and two actions: listen (0; features kept, hear learned with every f'_j a
// candidate, p 1/2) and open (1; features redrawn uniformly, hear uniform and known). Prior
// counts of hear: rows keyed by the tiger when f0' is a parent (correct, 10 - correct), (5, 5)
// otherwise, replicated over the other parents (as the tiger domain's prior does).
struct TigerLike {
  int features = 2;
  double correct = 6.0;
  int max_in_degree = -1;
  bool uniform_start = true;
  bool open_keeps = false;  // open keeps the features (identity) instead of redrawing them
};

BayesAdaptiveSpec tiger_like(const TigerLike& o) {
  const int n = o.features;
  BayesAdaptiveSpec spec;
  std::vector<int> cards(static_cast<std::size_t>(n), 2);
  spec.state_space = bn::FactoredSpace::from_cardinalities(cards, "f");
  spec.observation_space = bn::FactoredSpace::from_cardinalities(std::vector<int>{2}, "hear");
  spec.num_actions = 2;
  spec.start = bn::Network(bn::TwoSliceStructure({}, cards));
  for (int j = 0; j < n; ++j) {
    spec.start.table(j).set_row(0, std::vector<double>{1.0, o.uniform_start || j > 0 ? 1.0 : 2.0});
  }
  bn::StructurePrior listen(n, n + 1, 0.0, false);
  for (int j = 0; j < n; ++j) {
    listen.require_edge(j, j);
    listen.set_edge_probability(n + j, n, 0.5);
  }
  if (o.max_in_degree >= 0) listen.set_max_in_degree(o.max_in_degree);
  bn::StructurePrior open(n, n + 1, 0.0, false);
  if (o.open_keeps) {
    for (int j = 0; j < n; ++j) open.require_edge(j, j);
  }
  spec.structure_prior = {listen, open};
  std::vector<bool> learned_listen(static_cast<std::size_t>(n + 1), false);
  learned_listen[static_cast<std::size_t>(n)] = true;
  spec.learned = {learned_listen, std::vector<bool>(static_cast<std::size_t>(n + 1), false)};
  const double correct = o.correct;
  spec.prior_counts = [n, correct](int a, int j, std::span<const int> parents,
                                   bn::CountTable& out) {
    for (int c = 0; c < out.num_configs(); ++c) {
      double r0 = 1.0, r1 = 1.0;
      if (j < n) {
        // Transitions: identity under listen (and under open when it keeps), else uniform.
        if (!parents.empty()) {
          const int v = c;  // one parent: its value
          r0 = v == 0 ? 1.0 : 0.0;
          r1 = 1.0 - r0;
        }
      } else if (a == 0) {
        int tiger = -1;
        for (std::size_t k = 0; k < parents.size(); ++k) {
          if (parents[k] == n) tiger = static_cast<int>(k);
        }
        if (tiger < 0) {
          r0 = r1 = 5.0;
        } else {
          const int v = (c >> (static_cast<int>(parents.size()) - 1 - tiger)) & 1;
          r0 = v == 0 ? correct : 10.0 - correct;
          r1 = 10.0 - r0;
        }
      }
      out.set(c, 0, r0);
      out.set(c, 1, r1);
    }
  };
  return spec;
}

// Episodes of listens (hear values), each ended by an open (its observation 0) when `open`.
History listens(const std::vector<std::vector<int>>& episodes, bool open = true) {
  History h(1);
  for (const auto& ep : episodes) {
    h.begin_episode();
    for (int v : ep) h.add(0, Percept{std::span<const int>(&v, 1), 0.0, false});
    if (!open) continue;
    const int o = 0;
    h.add(1, Percept{std::span<const int>(&o, 1), 0.0, true});
  }
  return h;
}

// The brute-force posterior of each parent set of hear (graph sets differ only there).
void expect_matches_enumeration(const BayesAdaptiveModel& model, const History& h) {
  const fbrl::testing::ExactPosterior brute = fbrl::testing::exact_posterior(model, h);
  const ExactParentPosterior exact =
      exact_parent_posterior(model, h, 0, model.num_state_features());
  ASSERT_TRUE(exact.complete);
  ASSERT_EQ(exact.sets.size(), brute.graph_sets.size());
  const int n = model.num_state_features();
  for (std::size_t g = 0; g < brute.graph_sets.size(); ++g) {
    const auto parents = brute.graph_sets[g].graphs[0].parents(n);
    const auto it = std::find_if(exact.sets.begin(), exact.sets.end(), [&](const auto& s) {
      return std::equal(s.parents.begin(), s.parents.end(), parents.begin(), parents.end());
    });
    ASSERT_NE(it, exact.sets.end());
    // Both are exact sums of the same terms in a different order: agreement to rounding.
    EXPECT_NEAR(it->probability, brute.graph_marginal(static_cast<int>(g)), 1e-10);
  }
}

TEST(ExactParentPosterior, MatchesEnumerationOnTinyHistories) {
  // The enumeration costs |S|^(steps + episodes): keep the histories tiny.
  const BayesAdaptiveModel two(tiger_like({}));
  expect_matches_enumeration(two, listens({{0, 0, 1}, {1, 1}, {0}}, false));
  expect_matches_enumeration(two, listens({{1, 1, 1, 0}, {0, 1}}, false));
  expect_matches_enumeration(two, listens({{0, 1}, {1}}));  // with the opens
  // Three features (8 parent sets, up to 8 configurations), an uneven prior.
  const BayesAdaptiveModel three(tiger_like({.features = 3, .correct = 8.0}));
  expect_matches_enumeration(three, listens({{0, 0}, {1, 1}}, false));
  // An episode without listens and an empty history.
  expect_matches_enumeration(two, listens({{}, {1, 0, 0}}, false));
  expect_matches_enumeration(two, History(1));
}

TEST(ExactParentPosterior, ExchangeableFeaturesAndTheEdgeProbability) {
  const BayesAdaptiveModel model(tiger_like({.features = 3}));
  const History h = listens({{0, 0, 0}, {1, 1, 1}, {0, 0}, {1, 1}});
  const ExactParentPosterior p = exact_parent_posterior(model, h, 0, 3);
  const auto find = [&](std::vector<int> parents) {
    for (const auto& s : p.sets)
      if (s.parents == parents) return s.probability;
    return -1.0;
  };
  // {f1'} and {f2'} (node ids 4, 5) are exchangeable: equal posteriors.
  EXPECT_DOUBLE_EQ(find({4}), find({5}));
  EXPECT_GT(find({3}), find({4}));  // the tiger's prior (6, 4) favours it
  double with_tiger = 0.0;
  for (const auto& s : p.sets)
    if (!s.parents.empty() && s.parents[0] == 3) with_tiger += s.probability;
  EXPECT_NEAR(p.edge_probability(3), with_tiger, 1e-15);
  // Restricted to at most one parent: not complete, renormalised over 4 sets.
  const ExactParentPosterior one = exact_parent_posterior(model, h, 0, 3, {.max_parents = 1});
  EXPECT_FALSE(one.complete);
  EXPECT_EQ(one.sets.size(), 4u);
  EXPECT_NEAR(one.sets[0].probability / find({3}),
              1.0 / (find({}) + find({3}) + find({4}) + find({5})), 1e-9);
}

TEST(ExactParentPosterior, RefusesWhatItCannotDo) {
  const History h = listens({{0, 1}});
  // A feature that does not start uniform.
  const BayesAdaptiveModel skewed(tiger_like({.uniform_start = false}));
  EXPECT_THROW((void)exact_parent_posterior(skewed, h, 0, 2), InvalidArgument);
  // Not an observation node, not learned.
  const BayesAdaptiveModel model(tiger_like({}));
  EXPECT_THROW((void)exact_parent_posterior(model, h, 0, 0), InvalidArgument);
  EXPECT_THROW((void)exact_parent_posterior(model, h, 1, 2), InvalidArgument);
  // A history where open (which redraws the features) comes before a later listen.
  History mixed(1);
  mixed.begin_episode();
  const int v = 0;
  mixed.add(0, Percept{std::span<const int>(&v, 1), 0.0, false});
  mixed.add(1, Percept{std::span<const int>(&v, 1), 0.0, false});
  mixed.add(0, Percept{std::span<const int>(&v, 1), 0.0, false});
  EXPECT_THROW((void)exact_parent_posterior(model, mixed, 0, 2), InvalidArgument);
  // ... which is fine when open keeps the features.
  const BayesAdaptiveModel keeps(tiger_like({.open_keeps = true}));
  EXPECT_NO_THROW((void)exact_parent_posterior(keeps, mixed, 0, 2));
  // The state limit.
  EXPECT_THROW((void)exact_parent_posterior(model, listens({{0, 1}, {1, 1}, {0, 0}, {1, 0}}), 0, 2,
                                            {.max_states = 3}),
               InvalidArgument);
}

// The long-history figure: 8 features (the tiger and 7 exchangeable ones), listening 85%
// accurate, prior (6, 4) with the tiger and (5, 5) without. Deterministic history: 100 episodes
// of 4 listens whose hear counts follow the 85% model's typical proportions. Restricted to at
// most one parent (larger sets have negligible posterior on long histories: each extra binary
// parent doubles the rows and costs a factor of order 1/sqrt(N) per row; the empty set cannot
// explain the per-episode agreement). Predicted: {tiger} : {f_j} -> (0.8 * 0.85 / 0.15)^2 / 2
// ~ 10, so P(tiger edge) ~ 10 / 17 ~ 0.6; assert within [0.5, 0.7].
TEST(ExactParentPosterior, LongHistoryTigerEdgeNearSixTenths) {
  const BayesAdaptiveModel model(tiger_like({.features = 8}));
  std::vector<std::vector<int>> episodes;
  // Per 4 listens the number heard on the tiger's side is Binomial(4, 0.85): 0..4 with
  // probabilities .0005 .0115 .0975 .368 .522; 50 episodes per side in about those proportions
  // (169 of 200 listens right, 84.5%).
  const int per_count[5] = {0, 1, 5, 18, 26};
  for (int side = 0; side < 2; ++side) {
    for (int correct = 0; correct <= 4; ++correct) {
      for (int e = 0; e < per_count[correct]; ++e) {
        std::vector<int> ep;
        for (int i = 0; i < 4; ++i) ep.push_back(i < correct ? side : 1 - side);
        episodes.push_back(ep);
      }
    }
  }
  const ExactParentPosterior p =
      exact_parent_posterior(model, listens(episodes), 0, 8, {.max_parents = 1});
  const double tiger = p.edge_probability(8);
  EXPECT_GT(tiger, 0.5);
  EXPECT_LT(tiger, 0.7);
  double ratio = 0.0;
  for (const auto& s : p.sets)
    if (s.parents == std::vector<int>{9}) ratio = p.sets[0].probability / s.probability;
  RecordProperty("tiger_edge_probability", std::to_string(tiger));
  RecordProperty("ratio_tiger_to_fj", std::to_string(ratio));
  std::printf("P(tiger edge) = %.4f, {tiger} : {f_j} = %.3f\n", tiger, ratio);
}

// Why the learned listening model stays spread over many parent sets when the agent listens
// little (docs/studies/factored-tiger-listening.md). The tiger and 2
// exchangeable features, at most 2 parents of hear (prior: P(|S| = 0, 1, 2) = 1/7, 3/7, 3/7,
// every edge 1/2). 16 episodes of 2 listens, 85% accurate, in typical proportions (12 agreeing
// pairs, 4 split): the exact posterior puts more than the prior's 3/7 on two parents. A pair
// carries the only evidence about hear's rows (whether its two listens agree), and says little
// about which row its episode used, so the data do not penalise the superfluous rows of a latent
// extra parent. Measured 0.56 (random histories of 12 to 30 such episodes: 0.50 to 0.57);
// asserted with a margin of 0.05 over the prior, far above rounding (the program is exact).
// 16 episodes of 2 listens in typical proportions at 85% accuracy: 12 agreeing pairs, 4 split.
std::vector<std::vector<int>> typical_pairs() {
  std::vector<std::vector<int>> pairs;
  for (int e = 0; e < 16; ++e) {
    const int side = e % 2;
    pairs.push_back({side, e < 12 ? side : 1 - side});
  }
  return pairs;
}

TEST(ExactParentPosterior, PairsOfListensDoNotPenaliseSuperfluousParents) {
  const BayesAdaptiveModel model(tiger_like({.features = 3, .max_in_degree = 2}));
  const ExactParentPosterior p = exact_parent_posterior(model, listens(typical_pairs()), 0, 3);
  ASSERT_TRUE(p.complete);
  double two = 0.0;
  for (const auto& s : p.sets) two += s.parents.size() == 2 ? s.probability : 0.0;
  RecordProperty("two_parents", std::to_string(two));
  EXPECT_GT(two, 3.0 / 7.0 + 0.05);
}

// The Gibbs chain on that history finds the same spread: its parent-set frequencies match the
// exact posterior over all 7 admitted sets. 8 chains of 3000 recorded iterations after 100,
// started from the three two-parent sets in turn. Bound: 5 standard errors of the mean over
// the chains (the spread between chains includes the autocorrelation; with 7 degrees of freedom
// 5 s.e. is a two-sided tail below 0.2%), plus 0.005. The s.e. are about 0.003, so the bound is
// about 0.02, while the exact probabilities depart from the prior's 1/7 per set by up to 0.09.
TEST(ExactParentPosterior, TheChainMatchesItOnPairsOfListens) {
  const BayesAdaptiveModel model(tiger_like({.features = 3, .max_in_degree = 2}));
  const History h = listens(typical_pairs());
  const ExactParentPosterior exact = exact_parent_posterior(model, h, 0, 3);
  ASSERT_EQ(exact.sets.size(), 7u);
  const int n = model.num_state_features();
  const std::vector<std::vector<int>> starts{{n, n + 1}, {n, n + 2}, {n + 1, n + 2}};
  constexpr int kChains = 8, kBurnIn = 100, kSamples = 3000;
  std::vector<std::vector<double>> freq(kChains, std::vector<double>(exact.sets.size(), 0.0));
  for (int c = 0; c < kChains; ++c) {
    bn::Rng rng(bn::derive_seed(fbrl::testing::seed(1240), static_cast<std::uint64_t>(c)));
    std::vector<bn::TwoSliceStructure> graphs{model.required_structure(0),
                                              model.required_structure(1)};
    graphs[0].set_parents(n, starts[static_cast<std::size_t>(c) % starts.size()]);
    BayesAdaptiveGibbs chain(model, h);
    ASSERT_TRUE(chain.initialize(graphs, rng));
    for (int i = 0; i < kBurnIn; ++i) chain.iterate(rng);
    for (int i = 0; i < kSamples; ++i) {
      chain.iterate(rng);
      const auto parents = chain.graphs()[0].parents(n);
      const auto it = std::find_if(exact.sets.begin(), exact.sets.end(), [&](const auto& s) {
        return std::equal(s.parents.begin(), s.parents.end(), parents.begin(), parents.end());
      });
      ASSERT_NE(it, exact.sets.end());
      freq[static_cast<std::size_t>(c)][static_cast<std::size_t>(it - exact.sets.begin())] +=
          1.0 / kSamples;
    }
  }
  for (std::size_t s = 0; s < exact.sets.size(); ++s) {
    double mean = 0.0, var = 0.0;
    for (int c = 0; c < kChains; ++c) mean += freq[static_cast<std::size_t>(c)][s] / kChains;
    for (int c = 0; c < kChains; ++c) {
      const double d = freq[static_cast<std::size_t>(c)][s] - mean;
      var += d * d / (kChains - 1);
    }
    const double se = std::sqrt(var / kChains);
    EXPECT_NEAR(mean, exact.sets[s].probability, 5.0 * se + 0.005) << "parent set " << s;
  }
}

}  // namespace
}  // namespace fbrl::inference
