// Tests of the exact symmetry moves (symmetry.hpp, BayesAdaptiveGibbs::symmetry_move) and of the
// published sampler's bookkeeping (original_sampler.hpp) on a two-feature tiger: the tiger and
// one uninformative feature f, both hidden, uniform at each episode start and unchanged by
// listening; `hear` is learned with candidate parents tiger' and f'. The exact posterior over
// (parents(hear), every episode's state) is enumerated.
#include "fbrl/inference/symmetry.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/score.hpp"
#include "fbrl/inference/gibbs_chain.hpp"
#include "fbrl/inference/original_sampler.hpp"
#include "fbrl/inference/reinvigoration.hpp"
#include "fbrl_test.hpp"

namespace fbrl::inference {
namespace {

// Node ids: inputs tiger 0, f 1; outputs tiger' 2, f' 3, hear 4 (output index 2).
constexpr int kTigerNext = 2;
constexpr int kFNext = 3;
constexpr int kHear = 2;

struct TigerOptions {
  double f_start_left = 1.0;   // start counts of f = 0 (f = 1 has 1): 1 is uniform
  bool tiger_reads_f = false;  // the known CPT of tiger' reads f: tiger' = tiger xor f
  bool with_candidates = true;
};

// One action (listen). The prior counts of hear: (6, 4) / (4, 6) by the tiger's value when
// tiger' is a parent, (5, 5) otherwise, as in Factored Tiger.
BayesAdaptiveSpec tiger_spec(const TigerOptions& o = {}) {
  BayesAdaptiveSpec spec;
  const std::vector<int> two{2, 2};
  spec.state_space = bn::FactoredSpace({{"tiger", 2, {"left", "right"}}, {"f", 2, {}}});
  spec.observation_space = bn::FactoredSpace({{"hear", 2, {"hear-left", "hear-right"}}});
  spec.num_actions = 1;
  spec.start = bn::Network(bn::TwoSliceStructure({}, two));
  spec.start.table(0).set_row(0, std::vector<double>{1.0, 1.0});
  spec.start.table(1).set_row(0, std::vector<double>{o.f_start_left, 1.0});
  bn::StructurePrior prior(2, 3, 0.0, false);
  if (o.tiger_reads_f) {
    prior.require_edge(0, 0);
    prior.require_edge(1, 0);
  } else {
    prior.require_edge(0, 0);
  }
  prior.require_edge(1, 1);
  if (o.with_candidates) {
    prior.set_edge_probability(kTigerNext, kHear, 0.5);
    prior.set_edge_probability(kFNext, kHear, 0.5);
  } else {
    prior.require_edge(kTigerNext, kHear);
  }
  spec.structure_prior = {prior};
  spec.learned = {{false, false, true}};
  const bool reads = o.tiger_reads_f;
  spec.prior_counts = [reads](int, int j, std::span<const int> parents, bn::CountTable& out) {
    if (j == 0 || j == 1) {
      // Known identity (tiger' = tiger xor f when it reads f), large counts.
      for (int c = 0; c < out.num_configs(); ++c) {
        int v = c;
        if (j == 0 && reads) v = (c >> 1) ^ (c & 1);
        out.set(c, v & 1, 100.0);
      }
      return;
    }
    int tiger_pos = -1;
    for (std::size_t k = 0; k < parents.size(); ++k) {
      if (parents[k] == kTigerNext) tiger_pos = static_cast<int>(k);
    }
    for (int c = 0; c < out.num_configs(); ++c) {
      if (tiger_pos < 0) {
        out.set(c, 0, 5.0);
        out.set(c, 1, 5.0);
        continue;
      }
      const int tiger = (c >> (static_cast<int>(parents.size()) - 1 - tiger_pos)) & 1;
      out.set(c, 0, tiger == 0 ? 6.0 : 4.0);
      out.set(c, 1, tiger == 0 ? 4.0 : 6.0);
    }
  };
  return spec;
}

// ---- The finder -------------------------------------------------------------------------

std::vector<std::string> names(const BayesAdaptiveModel& model) {
  std::vector<std::string> out;
  for (const auto& s : find_symmetries(model)) out.push_back(s.describe(model.spec().state_space));
  return out;
}

TEST(SymmetryFinder, FindsEveryInvolutionOfTheTwoFeatureTiger) {
  const BayesAdaptiveModel model(tiger_spec());
  EXPECT_EQ(names(model), (std::vector<std::string>{"relabel tiger left<->right", "relabel f 0<->1",
                                                    "swap tiger<->f"}));
}

TEST(SymmetryFinder, ANonUniformStartRulesOutTheFeature) {
  const BayesAdaptiveModel model(tiger_spec({.f_start_left = 3.0}));
  EXPECT_EQ(names(model), (std::vector<std::string>{"relabel tiger left<->right"}));
}

TEST(SymmetryFinder, AFeatureAKnownCptReadsIsNotProposed) {
  // tiger' = tiger xor f: relabelling f changes that CPT, and tiger and f have different
  // parents; relabelling the tiger keeps it (1 - tiger' = (1 - tiger) xor f).
  const BayesAdaptiveModel model(tiger_spec({.tiger_reads_f = true}));
  EXPECT_EQ(names(model), (std::vector<std::string>{"relabel tiger left<->right"}));
}

TEST(SymmetryFinder, EvidenceThatReadsTheTigerRulesItOut) {
  BayesAdaptiveSpec spec = tiger_spec();
  spec.evidence = reward_terminal_evidence(
      [](std::span<const int> s, int, std::span<const int>) { return s[0] == 0 ? -1.0 : 1.0; },
      nullptr);
  const BayesAdaptiveModel model(std::move(spec));
  SymmetryFinderOptions options;
  options.evidence_probes = {{-1.0, false}, {1.0, false}};
  std::vector<std::string> found;
  for (const auto& s : find_symmetries(model, options)) {
    found.push_back(s.describe(model.spec().state_space));
  }
  EXPECT_EQ(found, (std::vector<std::string>{"relabel f 0<->1"}));
}

TEST(SymmetryFinder, MapFamilyPermutesTheCells) {
  const std::vector<int> cards{2, 2};
  const StateSymmetry swap = swap_features_symmetry(cards, 0, 1);
  // hear | (tiger', f') under the swap: parents stay {2, 3}, the configuration digits swap.
  const std::vector<int> node_cards{2, 2, 2, 2, 2};
  FamilyImage image;
  const std::vector<int> parents{2, 3};
  map_family(swap, 2, 2, node_cards, kHear, parents, image);
  EXPECT_EQ(image.child, kHear);
  EXPECT_EQ(image.parents, parents);
  // config (t, f) = 2t + f -> 2f + t; cell = 2 config + v.
  EXPECT_EQ(image.cell_map, (std::vector<int>{0, 1, 4, 5, 2, 3, 6, 7}));
  const StateSymmetry flip = relabel_values_symmetry(cards, 0, 0, 1);
  const std::vector<int> tiger{2};
  map_family(flip, 2, 2, node_cards, kHear, tiger, image);
  EXPECT_EQ(image.cell_map, (std::vector<int>{2, 3, 0, 1}));
  EXPECT_THROW((void)swap_features_symmetry(std::vector<int>{2, 3}, 0, 1), InvalidArgument);
  EXPECT_THROW((void)relabel_values_symmetry(cards, 0, 1, 1), InvalidArgument);
}

// ---- Exact posterior by enumeration ---------------------------------------------------------

// E episodes of L listens; the true tiger of each episode and its observations (accuracy
// 0.85) from a fixed seed.
constexpr int kEpisodes = 10;
constexpr int kListens = 20;

struct Data {
  History history{1};
  std::vector<int> tiger;  // the true tiger per episode
};

Data make_data() {
  Data d;
  bn::Rng rng(fbrl::testing::seed(1201));
  for (int e = 0; e < kEpisodes; ++e) {
    d.history.begin_episode();
    const int t = static_cast<int>(rng.below(2));
    d.tiger.push_back(t);
    for (int l = 0; l < kListens; ++l) {
      const int o = rng.uniform() < 0.85 ? t : 1 - t;
      d.history.add(0, Percept{std::span<const int>(&o, 1), 0.0, false});
    }
  }
  return d;
}

// Parent sets of hear: 0 = {}, 1 = {tiger'}, 2 = {f'}, 3 = {tiger', f'}.
int parent_set(const bn::TwoSliceStructure& g) {
  int k = 0;
  for (int p : g.parents(kHear)) k |= p == kTigerNext ? 1 : (p == kFNext ? 2 : 0);
  return k;
}
std::vector<int> parents_of(int set) {
  std::vector<int> p;
  if (set & 1) p.push_back(kTigerNext);
  if (set & 2) p.push_back(kFNext);
  return p;
}

// Whether most episodes' tiger is the mirror of the truth.
bool mirrored(const std::vector<int>& tiger, const std::vector<int>& truth) {
  int wrong = 0;
  for (std::size_t e = 0; e < truth.size(); ++e) wrong += tiger[e] != truth[e] ? 1 : 0;
  return 2 * wrong > static_cast<int>(truth.size());
}

struct Exact {
  double set[4] = {0, 0, 0, 0};       // P(parents(hear) = set | h)
  double mirrored_given_tiger = 0.0;  // P(mirrored | parents = {tiger'}, h)
};

// pi(G, x) = p(G) start(x) BD(hear | G, x); every G has prior 1/4 and every x start 4^-E, so
// both cancel. Each episode's state is constant (listening changes nothing): 4^E assignments.
Exact exact_posterior(const BayesAdaptiveModel& model, const Data& d) {
  std::vector<int> left(kEpisodes, 0);
  for (int e = 0; e < kEpisodes; ++e) {
    for (std::int64_t g = d.history.episode_begin(e); g < d.history.episode_end(e); ++g) {
      left[e] += d.history.observation(g)[0] == 0 ? 1 : 0;
    }
  }
  Exact out;
  bn::CountTable priors[4];
  for (int s = 0; s < 4; ++s) model.prior_counts(0, kHear, parents_of(s), priors[s]);
  std::vector<int> tiger(kEpisodes), f(kEpisodes);
  const int total = 1 << (2 * kEpisodes);
  // Weights relative to a reference score (the log scores span far less than 700 nats here).
  double reference = 0.0;
  bool first = true;
  double z = 0.0, mirror = 0.0;
  for (int x = 0; x < total; ++x) {
    for (int e = 0; e < kEpisodes; ++e) {
      tiger[e] = (x >> (2 * e)) & 1;
      f[e] = (x >> (2 * e + 1)) & 1;
    }
    const bool is_mirrored = mirrored(tiger, d.tiger);
    for (int s = 0; s < 4; ++s) {
      std::array<double, 8> counts{};
      for (int e = 0; e < kEpisodes; ++e) {
        int config = 0;
        if (s == 1) config = tiger[e];
        if (s == 2) config = f[e];
        if (s == 3) config = 2 * tiger[e] + f[e];
        counts[static_cast<std::size_t>(config) * 2] += left[e];
        counts[static_cast<std::size_t>(config) * 2 + 1] += kListens - left[e];
      }
      const double score = bn::bd_family_score(
          priors[s], std::span<const double>(
                         counts.data(), static_cast<std::size_t>(priors[s].num_configs()) * 2));
      if (first) {
        reference = score;
        first = false;
      }
      const double w = std::exp(score - reference);
      out.set[s] += w;
      z += w;
      if (s == 1 && is_mirrored) mirror += w;
    }
  }
  out.mirrored_given_tiger = mirror / out.set[1];
  for (double& p : out.set) p /= z;
  return out;
}

// A particle of `set` whose hear counts are `strength` observations per row pointing the
// given way: `flip` mirrors the tiger rows (hear-left given tiger-right).
BayesAdaptiveParticle adversarial_particle(const BayesAdaptiveModel& model, int set, bool flip) {
  bn::TwoSliceStructure g = model.required_structure(0);
  g.set_parents(kHear, parents_of(set));
  bn::Network net = model.prior_network(0, g);
  bn::CountTable& hear = net.table(kHear);
  for (int c = 0; c < hear.num_configs(); ++c) {
    // The "informative" digit: the tiger's for {tiger'} and {tiger', f'}, f's for {f'}.
    const int digit = set == 2 ? c : (set == 3 ? c >> 1 : c);
    const int says = flip ? 1 - digit : digit;
    hear.set(c, says, 200.0);
    hear.set(c, 1 - says, 20.0);
  }
  return model.make_particle(std::vector<bn::Network>{net});
}

struct Estimate {
  double set[4] = {0, 0, 0, 0};
  double set_sd[4] = {0, 0, 0, 0};  // standard error of the mean over chains
  double mirrored_given_tiger = 0.0;
  double mirrored_sd = 0.0;
};

// `chains` chains, each started from the adversarial particle, `burn_in` then `samples`
// recorded iterations.
Estimate run_chains(const BayesAdaptiveModel& model, const Data& d, int start_set, bool flip,
                    int symmetry_moves, int chains, int burn_in, int samples) {
  Estimate out;
  std::vector<std::array<double, 4>> per_set;
  std::vector<double> per_mirror;
  for (int c = 0; c < chains; ++c) {
    bn::Rng rng(bn::derive_seed(fbrl::testing::seed(1202), static_cast<std::uint64_t>(c)));
    BayesAdaptiveGibbs chain(model, d.history, {.symmetry_moves_per_iteration = symmetry_moves});
    EXPECT_TRUE(chain.initialize(adversarial_particle(model, start_set, flip), rng));
    for (int i = 0; i < burn_in; ++i) chain.iterate(rng);
    std::array<double, 4> sets{0, 0, 0, 0};
    double tiger_samples = 0.0, mirror = 0.0;
    std::vector<int> tiger(kEpisodes);
    for (int i = 0; i < samples; ++i) {
      chain.iterate(rng);
      const int s = parent_set(chain.graphs()[0]);
      sets[static_cast<std::size_t>(s)] += 1.0 / samples;
      if (s != 1) continue;
      for (int e = 0; e < kEpisodes; ++e) tiger[e] = chain.hmm().decode(chain.states(e)[0])[0];
      tiger_samples += 1.0;
      mirror += mirrored(tiger, d.tiger) ? 1.0 : 0.0;
    }
    per_set.push_back(sets);
    per_mirror.push_back(tiger_samples > 0 ? mirror / tiger_samples : 0.0);
  }
  const auto mean_sd = [&](auto get, double& mean, double& sd) {
    mean = 0.0;
    for (int c = 0; c < chains; ++c) mean += get(c) / chains;
    double v = 0.0;
    for (int c = 0; c < chains; ++c) v += (get(c) - mean) * (get(c) - mean);
    sd = std::sqrt(v / (chains - 1) / chains);
  };
  for (int s = 0; s < 4; ++s) {
    mean_sd(
        [&](int c) { return per_set[static_cast<std::size_t>(c)][static_cast<std::size_t>(s)]; },
        out.set[s], out.set_sd[s]);
  }
  mean_sd([&](int c) { return per_mirror[static_cast<std::size_t>(c)]; }, out.mirrored_given_tiger,
          out.mirrored_sd);
  return out;
}

class SymmetryMoves : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = std::make_shared<const BayesAdaptiveModel>(tiger_spec());
    data_ = std::make_unique<Data>(make_data());
    exact_ = std::make_unique<Exact>(exact_posterior(*model_, *data_));
  }
  static std::shared_ptr<const BayesAdaptiveModel> model_;
  static std::unique_ptr<Data> data_;
  static std::unique_ptr<Exact> exact_;
};
std::shared_ptr<const BayesAdaptiveModel> SymmetryMoves::model_;
std::unique_ptr<Data> SymmetryMoves::data_;
std::unique_ptr<Exact> SymmetryMoves::exact_;

TEST_F(SymmetryMoves, TheExactPosteriorPrefersTheTigerAndHasNoMirror) {
  // What the tests below compare against (enumerated: P({}, {tiger'}, {f'}, {tiger', f'}) =
  // 4e-23, 0.865, 0.081, 0.053; mirrored share under {tiger'} 0.001): the tiger edge beats the
  // exchangeable feature, and the mirror image has almost no mass.
  EXPECT_GT(exact_->set[1], 5.0 * exact_->set[2]);
  EXPECT_LT(exact_->mirrored_given_tiger, 0.01);
}

// From a mirrored start (parents {tiger'}, every tiger mirrored) and from the wrong feature
// ({f'}), 8 chains of 3000 recorded iterations. Bound: 5 standard errors of the mean over the
// chains (the between-chain spread includes the autocorrelation; 7 degrees of freedom make
// 5 s.e. a two-sided tail below 0.2%), plus 0.01 for the mirrored mass, which the exact answer
// puts near 0 where the spread between chains is itself near 0.
TEST_F(SymmetryMoves, OnTheChainsMatchTheExactPosteriorFromAdversarialStarts) {
  for (const auto& [set, flip] : {std::pair{1, true}, std::pair{2, false}}) {
    const Estimate est = run_chains(*model_, *data_, set, flip, 1, 8, 100, 3000);
    for (int s = 0; s < 4; ++s) {
      EXPECT_NEAR(est.set[s], exact_->set[s], 5.0 * est.set_sd[s] + 0.01)
          << "start " << set << (flip ? " mirrored" : "") << ", parent set " << s;
    }
    EXPECT_NEAR(est.mirrored_given_tiger, exact_->mirrored_given_tiger,
                5.0 * est.mirrored_sd + 0.01)
        << "start " << set;
  }
}

// The first 100 iterations (no burn-in; a reinvigoration runs a few tens per chain) of the same
// chains with the moves off and on. Off documents the old chain's stuck behaviour, asserted so
// that the test keeps meaning something: from the mirrored start it stays mirrored (exact share
// 0.001; measured 0.97), from {f'} it rarely reaches the tiger edge (exact 0.87; measured 0.17).
// On, both starts are left at once (measured 0.007 and 0.92). The margins are several times
// the spread between chains (s.e. 0.03 and 0.09 off, 0.004 and 0.02 on).
TEST_F(SymmetryMoves, OffTheChainsStayWhereTheyStarted) {
  ASSERT_LT(exact_->mirrored_given_tiger, 0.01);
  ASSERT_GT(exact_->set[1], 0.8);
  const Estimate off_mirror = run_chains(*model_, *data_, 1, true, 0, 8, 0, 100);
  const Estimate off_f = run_chains(*model_, *data_, 2, false, 0, 8, 0, 100);
  EXPECT_GT(off_mirror.mirrored_given_tiger, 0.7);
  EXPECT_LT(off_f.set[1], 0.5);
  const Estimate on_mirror = run_chains(*model_, *data_, 1, true, 1, 8, 0, 100);
  const Estimate on_f = run_chains(*model_, *data_, 2, false, 1, 8, 0, 100);
  EXPECT_LT(on_mirror.mirrored_given_tiger, 0.05);
  EXPECT_GT(on_f.set[1], 0.7);
}

TEST_F(SymmetryMoves, TheChainProposesTheModelsSymmetriesAndKeepsExactCounts) {
  bn::Rng rng(fbrl::testing::seed(1203));
  BayesAdaptiveGibbs chain(*model_, data_->history);
  ASSERT_EQ(chain.symmetries().size(), 3u);
  ASSERT_TRUE(chain.initialize(adversarial_particle(*model_, 1, true), rng));
  for (int i = 0; i < 200; ++i) {
    chain.iterate(rng);
    // The counts of hear are prior + a recount of the relabelled sequences.
    const auto& g = chain.graphs()[0];
    bn::CountTable expected;
    model_->prior_counts(0, kHear, g.parents(kHear), expected);
    for (int e = 0; e < kEpisodes; ++e) {
      const auto seq = chain.states(e);
      for (std::int64_t t = data_->history.episode_begin(e); t < data_->history.episode_end(e);
           ++t) {
        const auto s = chain.hmm().decode(
            seq[static_cast<std::size_t>(t - data_->history.episode_begin(e)) + 1]);
        std::vector<int> node{0, 0, s[0], s[1], data_->history.observation(t)[0]};
        expected.add(g.parent_config(kHear, node), node[4]);
      }
    }
    ASSERT_EQ(chain.counts(0).table(kHear), expected) << "iteration " << i;
  }
  EXPECT_GT(chain.symmetry_statistics().accepted, 0u);
  EXPECT_GT(chain.symmetry_statistics().rejected, 0u);
  EXPECT_EQ(chain.symmetry_statistics().proposed, 200u);
}

// ---- The original sampler ---------------------------------------------------------------

TEST_F(SymmetryMoves, OriginalSamplerMakesAParticleOnlyPerAcceptedMove) {
  bn::Rng rng(fbrl::testing::seed(1204));
  std::vector<BayesAdaptiveParticle> current{adversarial_particle(*model_, 2, false)};
  ReinvigorationOptions options;
  options.num_particles = 30;
  options.gibbs.variant = McmcVariant::original;
  const ReinvigorationResult r =
      Reinvigorator(options).run(*model_, data_->history, current, {}, rng);
  ASSERT_EQ(r.status, ReinvigorationStatus::ok);
  ASSERT_EQ(r.particles.size(), 30u);
  EXPECT_EQ(r.padded_particles, 0);
  EXPECT_EQ(r.graph_moves.accepted, 30u);  // it stops at the 30th accepted move
  EXPECT_EQ(r.graph_moves.proposed, static_cast<std::uint64_t>(r.iterations));
  EXPECT_GT(r.graph_moves.rejected, 0u);  // and rejected moves made no particle
  EXPECT_EQ(r.symmetry_moves.proposed, 0u);
  // Graphs change only on accepted moves and each makes a particle: consecutive particles
  // differ by exactly one edge of hear.
  for (std::size_t i = 1; i < r.particles.size(); ++i) {
    const int a = parent_set(r.particles[i - 1].graph(0));
    const int b = parent_set(r.particles[i].graph(0));
    EXPECT_EQ(__builtin_popcount(static_cast<unsigned>(a ^ b)), 1) << "particle " << i;
  }
  // The first particle is one move from the starting particle's {f'}.
  EXPECT_EQ(__builtin_popcount(static_cast<unsigned>(parent_set(r.particles[0].graph(0)) ^ 2)), 1);
}

// Every iteration's CPTs have the shape of the graphs they were made for, also in the iteration
// after an accepted move (whose FFBS ran under the networks from before the move).
TEST_F(SymmetryMoves, OriginalSamplerKeepsItsCptsShapedLikeTheirGraphs) {
  bn::Rng rng(fbrl::testing::seed(1206));
  BayesAdaptiveGibbs chain(*model_, data_->history, {.variant = McmcVariant::original});
  ASSERT_TRUE(chain.initialize(adversarial_particle(*model_, 2, false), rng));
  std::vector<BayesAdaptiveParticle> out;
  int accepted = 0;
  for (int i = 0; i < 200; ++i) {
    accepted += chain.iterate_original(rng, out) ? 1 : 0;
    const bn::Network& theta = chain.parameters(0);
    for (int j = 0; j < theta.structure().num_outputs(); ++j) {
      ASSERT_EQ(theta.table(j).num_configs(), theta.structure().num_parent_configs(j))
          << "iteration " << i << " output " << j;
    }
    ASSERT_TRUE(std::isfinite(chain.log_likelihood())) << "iteration " << i;
  }
  EXPECT_GT(accepted, 0);
}

TEST_F(SymmetryMoves, OriginalSamplerStopsAtItsCapWhenNothingIsAccepted) {
  // The known structure: no candidate edge, so no move is ever proposed or accepted.
  const BayesAdaptiveModel known(tiger_spec({.with_candidates = false}));
  bn::Rng rng(fbrl::testing::seed(1205));
  std::vector<bn::TwoSliceStructure> graphs{known.required_structure(0)};
  std::vector<BayesAdaptiveParticle> current{known.make_prior_particle(graphs)};
  ReinvigorationOptions options;
  options.num_particles = 5;
  options.gibbs.variant = McmcVariant::original;
  const ReinvigorationResult r =
      reinvigorate_original(known, data_->history, current, {}, options, rng);
  ASSERT_EQ(r.status, ReinvigorationStatus::ok);
  EXPECT_EQ(r.particles.size(), 5u);
  EXPECT_EQ(r.padded_particles, 5);
  EXPECT_EQ(r.iterations, 5 * kOriginalIterationsPerParticle);
  EXPECT_EQ(r.graph_moves.accepted, 0u);
}

}  // namespace
}  // namespace fbrl::inference
