// Tests of the DBN HMM adapter and the MH-within-Gibbs reinvigoration against exact answers:
// brute-force sums over state sequences and the exact posterior over (graph, current state).
#include "fbrl/inference/reinvigoration.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "exact_posterior.hpp"
#include "fbrl/bn/error.hpp"
#include "fbrl/bn/score.hpp"
#include "fbrl_test.hpp"

namespace fbrl::inference {
namespace {

using fbrl::testing::exact_posterior;
using fbrl::testing::ExactPosterior;
using fbrl::testing::graph_set_index;
using fbrl::testing::make_history;
using fbrl::testing::tiny_history;
using fbrl::testing::tiny_spec;
using fbrl::testing::TinyOptions;

std::shared_ptr<const BayesAdaptiveModel> tiny_model(const TinyOptions& options = {}) {
  return std::make_shared<const BayesAdaptiveModel>(tiny_spec(options));
}

std::vector<bn::TwoSliceStructure> required_graphs(const BayesAdaptiveModel& model) {
  std::vector<bn::TwoSliceStructure> g;
  for (int a = 0; a < model.num_actions(); ++a) g.push_back(model.required_structure(a));
  return g;
}

// ---- The BD score with zero-count conventions -------------------------------------------

TEST(DirichletMultinomial, EqualsTheSequentialPredictiveAndTheBdScore) {
  bn::Rng rng(fbrl::testing::seed(30));
  for (int trial = 0; trial < 200; ++trial) {
    const int q = 1 + static_cast<int>(rng.below(3));
    const int k = 2 + static_cast<int>(rng.below(2));
    bn::CountTable prior(q, k);
    const bool positive = trial % 2 == 0;
    for (int c = 0; c < q; ++c) {
      const bool empty_row = !positive && rng.below(3) == 0;
      for (int v = 0; v < k; ++v) {
        const bool zero = empty_row || (!positive && rng.below(3) == 0);
        prior.set(c, v, zero ? 0.0 : 0.25 + 2.0 * rng.uniform());
      }
    }
    // Data drawn so that it often (not always) respects the zeros.
    std::vector<double> counts(static_cast<std::size_t>(q) * k, 0.0);
    bn::CountTable predictive = prior;
    double sequential = 0.0;
    const int n = static_cast<int>(rng.below(6));
    for (int i = 0; i < n; ++i) {
      const int c = static_cast<int>(rng.below(static_cast<std::uint64_t>(q)));
      const int v = rng.below(4) == 0 ? static_cast<int>(rng.below(static_cast<std::uint64_t>(k)))
                                      : predictive.sample(c, rng);
      // The Polya urn: P(v | data so far) = (a_v + n_v) / (a + n), an empty row uniform.
      sequential += predictive.log_expected(c, v);
      predictive.add(c, v);
      counts[static_cast<std::size_t>(c) * k + v] += 1.0;
    }
    const double score = bn::bd_family_score(prior, counts);
    ASSERT_FALSE(std::isnan(score));
    if (sequential == -INFINITY) {
      EXPECT_EQ(score, -INFINITY) << trial;
    } else {
      EXPECT_NEAR(score, sequential, 1e-10) << trial;
    }
    if (positive) {
      bn::CountTable data(q, k);
      for (int c = 0; c < q; ++c) {
        for (int v = 0; v < k; ++v) data.set(c, v, counts[static_cast<std::size_t>(c) * k + v]);
      }
      EXPECT_NEAR(score, bn::bd_family_score(prior, data), 1e-10) << trial;
    }
  }
  EXPECT_THROW((void)bn::bd_family_score(bn::CountTable(2, 2), std::vector<double>(3)),
               InvalidArgument);
}

TEST(DirichletRows, ZeroCellsStayZeroAndEmptyRowsBecomeVertices) {
  bn::CountTable counts(3, 3);
  counts.set_row(0, std::vector<double>{2.0, 0.0, 1.0});
  counts.set_row(1, std::vector<double>{0.0, 0.0, 0.0});
  counts.set_row(2, std::vector<double>{1e-300, 5.0, 0.0});
  bn::Rng rng(fbrl::testing::seed(31));
  bn::CountTable out;
  std::vector<int> vertex(3, 0);
  const int draws = 3000;
  for (int i = 0; i < draws; ++i) {
    sample_dirichlet_rows(counts, rng, out);
    EXPECT_EQ(out.count(0, 1), 0.0);
    EXPECT_EQ(out.count(2, 2), 0.0);
    int ones = 0;
    for (int v = 0; v < 3; ++v) {
      if (out.count(1, v) == 1.0) {
        ++ones;
        ++vertex[v];
      }
    }
    EXPECT_EQ(ones, 1);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(out.total(c), 1.0, 1e-12);
  }
  for (int v = 0; v < 3; ++v) {  // uniform vertices: 5-sigma binomial bound
    EXPECT_NEAR(vertex[v] / double(draws), 1.0 / 3, 5 * std::sqrt(2.0 / 9 / draws));
  }
}

// ---- The DBN HMM --------------------------------------------------------------------------

// Brute force: p(states, observations) of one episode under per-action networks.
struct BruteForce {
  std::vector<double> marginals;  // (T + 1) x S
  double log_likelihood = 0.0;
  std::map<std::vector<int>, double> sequences;  // normalised posterior of each sequence
};

BruteForce brute_force(const BayesAdaptiveModel& model, const std::vector<bn::Network>& nets,
                       const History& h, int episode) {
  const int n = model.num_state_features();
  const int S = 4;
  const int T = static_cast<int>(h.episode_length(episode));
  const std::int64_t g0 = h.episode_begin(episode);
  BruteForce out;
  out.marginals.assign(static_cast<std::size_t>(T + 1) * S, 0.0);
  std::vector<int> seq(T + 1), node(5);
  double z = 0.0;
  int combos = 1;
  for (int i = 0; i <= T; ++i) combos *= S;
  for (int idx = 0; idx < combos; ++idx) {
    int r = idx;
    for (int i = T; i >= 0; --i) {
      seq[i] = r % S;
      r /= S;
    }
    const auto& start = model.spec().start;
    double p = start.table(0).expected(0, seq[0] >> 1) * start.table(1).expected(0, seq[0] & 1);
    for (int t = 1; t <= T; ++t) {
      const std::int64_t g = g0 + t - 1;
      const int a = h.action(g);
      node = {seq[t - 1] >> 1, seq[t - 1] & 1, seq[t] >> 1, seq[t] & 1, h.observation(g)[0]};
      p *= nets[a].probability(node);
      if (model.spec().evidence) {
        p *= model.spec().evidence(std::span<const int>(node.data(), 2), a,
                                   std::span<const int>(node.data() + 2, 2), h.reward(g),
                                   h.terminal(g));
      }
    }
    (void)n;
    z += p;
    for (int t = 0; t <= T; ++t) out.marginals[static_cast<std::size_t>(t) * S + seq[t]] += p;
    if (p > 0) out.sequences[seq] = p;
  }
  for (double& v : out.marginals) v /= z;
  for (auto& [s, p] : out.sequences) p /= z;
  out.log_likelihood = std::log(z);
  return out;
}

std::vector<bn::Network> some_networks(const BayesAdaptiveModel& model, bn::Rng& rng) {
  std::vector<bn::Network> nets;
  for (int a = 0; a < model.num_actions(); ++a) {
    auto g = model.required_structure(a);
    if (a == 0) g.set_parents(2, {2, 3});
    if (a == 0) g.set_parents(1, {0, 1});
    bn::Network counts = model.prior_network(a, g);
    bn::Network theta = counts;
    for (int j = 0; j < model.num_outputs(); ++j) {
      sample_dirichlet_rows(counts.table(j), rng, theta.table(j));
    }
    nets.push_back(std::move(theta));
  }
  return nets;
}

class DbnHmmExactness : public ::testing::TestWithParam<bool> {};

TEST_P(DbnHmmExactness, SmoothingAndLikelihoodMatchBruteForce) {
  const bool evidence = GetParam();
  const auto model = tiny_model({.evidence = evidence});
  bn::Rng rng(fbrl::testing::seed(32));
  const auto nets = some_networks(*model, rng);
  // The reset action (1) in the middle splits the episode into independent segments.
  const History h = make_history(
      {{{0, 0, 0.0}, {0, 1, 1.0}, {1, 1}, {0, 0, 1.0}}, {{1, 0}, {0, 1, 0.0}, {0, 1, 1.0}}});
  DbnHmm hmm(model->state_cardinalities(), model->observation_cardinalities(), 2,
             model->spec().start, h, model->spec().evidence);
  for (int a = 0; a < 2; ++a) hmm.set_action_model(a, nets[a]);
  EXPECT_EQ(hmm.is_state_independent(1), !evidence);
  for (int e = 0; e < h.num_episodes(); ++e) {
    const auto exact = brute_force(*model, nets, h, e);
    std::vector<double> marginals(exact.marginals.size());
    const auto r = hmm.smooth(e, marginals);
    ASSERT_TRUE(r.ok());
    EXPECT_NEAR(r.log_likelihood, exact.log_likelihood, 1e-12);
    EXPECT_NEAR(hmm.log_likelihood(e).log_likelihood, exact.log_likelihood, 1e-12);
    for (std::size_t i = 0; i < marginals.size(); ++i) {
      EXPECT_NEAR(marginals[i], exact.marginals[i], 1e-12) << "episode " << e << " cell " << i;
    }
    // FFBS sequence frequencies: 20000 draws, TV within the 5-sigma bound of a multinomial.
    const int draws = 20000;
    std::map<std::vector<int>, double> freq;
    std::vector<int> states(static_cast<std::size_t>(h.episode_length(e) + 1));
    for (int d = 0; d < draws; ++d) {
      ASSERT_TRUE(hmm.sample(e, rng, states).ok());
      freq[states] += 1.0 / draws;
    }
    double tv = 0.0, sum_s = 0.0, sum_s2 = 0.0;
    for (const auto& [s, p] : exact.sequences) {
      tv += std::abs(freq[s] - p);
      const double var = p * (1 - p) / draws;
      sum_s += std::sqrt(var);
      sum_s2 += var;
    }
    for (const auto& [s, f] : freq) {
      if (!exact.sequences.count(s)) tv += f;  // impossible sequences must never be drawn
      EXPECT_TRUE(exact.sequences.count(s)) << "drew an impossible sequence";
    }
    tv *= 0.5;
    EXPECT_LT(tv, 0.5 * std::sqrt(2 / M_PI) * sum_s + 2.5 * std::sqrt((1 - 2 / M_PI) * sum_s2));
  }
}

INSTANTIATE_TEST_SUITE_P(Evidence, DbnHmmExactness, ::testing::Bool());

TEST(DbnHmm, ImpossibleEvidenceIsTypedNotNaN) {
  const auto model = tiny_model({.zero_counts = true});
  // Under the zero-count prior, o = 1 after "look" needs f0' as a parent of o: with the required
  // graph (no parent) the evidence is impossible.
  const History h = make_history({{{0, 1}}});
  DbnHmm hmm(model->state_cardinalities(), model->observation_cardinalities(), 2,
             model->spec().start, h);
  for (int a = 0; a < 2; ++a)
    hmm.set_action_model(a, model->prior_network(a, model->required_structure(a)));
  std::vector<int> states(2);
  bn::Rng rng(fbrl::testing::seed(33));
  const auto r = hmm.sample(0, rng, states);
  EXPECT_EQ(r.status, HmmStatus::impossible);
  EXPECT_EQ(r.log_likelihood, -INFINITY);
  DbnHmm unset(model->state_cardinalities(), model->observation_cardinalities(), 2,
               model->spec().start, h);
  EXPECT_THROW((void)unset.log_likelihood(0), InvalidArgument);
}

// ---- The Gibbs chain against the exact posterior ----------------------------------------

/// Runs `chains` independent chains from `init`, records (graph set, current state) every
/// iteration after burn-in, and returns the pooled histogram and the per-cell variance of the
/// pooled estimate, estimated from the spread between chains (which accounts for
/// autocorrelation without modelling it).
struct ChainEstimate {
  std::vector<double> p;
  std::vector<double> variance;
  double acceptance = 0.0;
};

template <class Init>
ChainEstimate run_chains(const BayesAdaptiveModel& model, const History& h,
                         const ExactPosterior& exact, GibbsOptions options, int chains, int burn_in,
                         int samples, std::uint64_t seed, Init&& init) {
  const std::size_t cells = exact.joint.size();
  std::vector<std::vector<double>> per_chain(static_cast<std::size_t>(chains),
                                             std::vector<double>(cells, 0.0));
  MhStatistics stats;
  bn::Rng start_rng(seed);
  for (int c = 0; c < chains; ++c) {
    bn::Rng rng(bn::derive_seed(seed, static_cast<std::uint64_t>(c)));
    BayesAdaptiveGibbs chain(model, h, options);
    EXPECT_TRUE(init(chain, rng));
    for (int i = 0; i < burn_in; ++i) chain.iterate(rng);
    for (int i = 0; i < samples; ++i) {
      chain.iterate(rng);
      const int g = graph_set_index(exact.graph_sets, chain.graphs());
      EXPECT_GE(g, 0);
      std::int32_t s = chain.current_state();
      if (s < 0) {  // empty current episode: the state is a start draw
        int values[2];
        model.sample_start_state(values, rng);
        s = values[0] * 2 + values[1];
      }
      per_chain[c][static_cast<std::size_t>(g) * exact.num_states + s] += 1.0 / samples;
    }
    stats += chain.graph_statistics();
  }
  ChainEstimate out;
  out.p.assign(cells, 0.0);
  out.variance.assign(cells, 0.0);
  for (std::size_t k = 0; k < cells; ++k) {
    double mean = 0.0;
    for (int c = 0; c < chains; ++c) mean += per_chain[c][k] / chains;
    double var = 0.0;
    for (int c = 0; c < chains; ++c) var += (per_chain[c][k] - mean) * (per_chain[c][k] - mean);
    out.p[k] = mean;
    out.variance[k] = var / (chains - 1) / chains;
  }
  out.acceptance = stats.valid_acceptance_rate();
  return out;
}

// The design effects (variance of the pooled estimate of 10 chains x 800 states after 50
// burn-in iterations, over that of independent draws) were measured over 150 independent runs:
// 1.5 (plain), 2.2 (evidence), 2.2 (zero counts), 1.4 (empty episodes). The tests use twice that.
struct GibbsCase {
  const char* name;
  TinyOptions options;
  double design;
};

class GibbsExactness : public ::testing::TestWithParam<GibbsCase> {};

TEST_P(GibbsExactness, MatchesTheExactPosteriorInTotalVariation) {
  const auto model = tiny_model(GetParam().options);
  const History h = tiny_history();
  const auto& exact =
      fbrl::testing::cached_exact_posterior(std::string("tiny/") + GetParam().name, *model, h);
  const int chains = 10, samples = 800;
  const auto est = run_chains(
      *model, h, exact, {}, chains, 50, samples, fbrl::testing::seed(40),
      [&](BayesAdaptiveGibbs& c, bn::Rng& rng) {
        // The required graphs, else prior draws (under the zero-count
        // prior only some graphs explain the history).
        if (c.initialize(required_graphs(*model), rng)) return true;
        for (int t = 0; t < 50; ++t) {
          if (c.initialize(std::vector<bn::TwoSliceStructure>{model->sample_structure(0, rng),
                                                              model->sample_structure(1, rng)},
                           rng)) {
            return true;
          }
        }
        return false;
      });
  const double tv = fbrl::testing::total_variation(est.p, exact.joint);
  const double bound = fbrl::testing::design_effect_tv_bound(exact.joint, double(chains) * samples,
                                                             GetParam().design);
  EXPECT_LT(tv, bound) << GetParam().name;
  EXPECT_GT(est.acceptance, 0.05);
  RecordProperty("tv", std::to_string(tv));
  RecordProperty("bound", std::to_string(bound));
}

INSTANTIATE_TEST_SUITE_P(Tiny, GibbsExactness,
                         ::testing::Values(GibbsCase{"plain", {}, 3.0},
                                           GibbsCase{"evidence", {.evidence = true}, 4.4},
                                           GibbsCase{"zero_counts", {.zero_counts = true}, 4.4}),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(GibbsExactnessEdgeCases, HistoryWithEmptyEpisodes) {
  const auto model = tiny_model();
  const History h = make_history({{{0, 1}, {1, 0}}, {}, {{0, 0}, {0, 1}}, {}});
  const auto& exact = fbrl::testing::cached_exact_posterior("tiny/empty-episodes", *model, h);
  const int chains = 10, samples = 800;
  const auto est = run_chains(*model, h, exact, {}, chains, 50, samples, fbrl::testing::seed(41),
                              [&](BayesAdaptiveGibbs& c, bn::Rng& rng) {
                                return c.initialize(required_graphs(*model), rng);
                              });
  // The current episode is empty: the state is independent of the graph and ~ start.
  EXPECT_LT(fbrl::testing::total_variation(est.p, exact.joint),
            fbrl::testing::design_effect_tv_bound(exact.joint, double(chains) * samples, 2.8));
}

TEST(GibbsExactnessEdgeCases, EmptyHistoryGivesThePrior) {
  const auto model = tiny_model();
  const History h(1);
  BayesAdaptiveGibbs chain(*model, h);
  bn::Rng rng(fbrl::testing::seed(42));
  ASSERT_TRUE(chain.initialize(required_graphs(*model), rng));
  EXPECT_EQ(chain.current_state(), -1);
  int with_edge = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    chain.iterate(rng);
    with_edge += chain.graphs()[0].has_edge(3, 2) ? 1 : 0;  // prior 0.4
  }
  // The chain is autocorrelated (one edge toggles per move out of 4): allow 4x the variance.
  EXPECT_NEAR(with_edge / double(n), 0.4, 5 * std::sqrt(4 * 0.24 / n));
}

// ---- The paper's expected-CPT variant ---------------------------------------------------

// One binary state that never changes (known identity transition), a uniform start, and an
// observation whose CPT is learned with a weak prior Dir(2, 2) in state 0 and a strong one
// Dir(50, 50) in state 1. Six observations o = 0. The exact posterior of s is
// p(s = 0) = DM_0 / (DM_0 + DM_1) with DM_0 = prod_{i<6} (2 + i) / (4 + i) = 1/12 and
// DM_1 = prod_{i<6} (50 + i) / (100 + i): 0.82226. The expected-CPT chain draws the state under
// CPTs that already contain the state's own observations, which favours the weakly specified
// state 0: it is the two-state chain with P(0 | 0) = a / (a + 2^-6), a = (8/10)^6, and
// P(0 | 1) = 2^-6 / (2^-6 + (56/106)^6), whose stationary p(s = 0) is 0.88143.
BayesAdaptiveSpec self_reinforcing_spec() {
  BayesAdaptiveSpec spec;
  spec.state_space = bn::FactoredSpace::from_cardinalities(std::vector<int>{2}, "s");
  spec.observation_space = bn::FactoredSpace::from_cardinalities(std::vector<int>{2}, "o");
  spec.num_actions = 1;
  spec.start = bn::Network(bn::TwoSliceStructure({}, {2}), 1.0);
  bn::StructurePrior prior(1, 2, 0.0, false);
  prior.require_edge(0, 0);  // s' | s
  prior.require_edge(1, 1);  // o | s'
  spec.structure_prior = {prior};
  spec.learned = {{false, true}};
  spec.prior_counts = [](int, int j, std::span<const int>, bn::CountTable& out) {
    if (j == 0) {
      out.set(0, 0, 100.0);
      out.set(1, 1, 100.0);
    } else {
      out.set_row(0, std::vector<double>{2.0, 2.0});
      out.set_row(1, std::vector<double>{50.0, 50.0});
    }
  };
  return spec;
}

TEST(ExpectedCptVariant, IsMeasurablyBiasedWhereTheDirichletDrawIsNot) {
  const BayesAdaptiveModel model(self_reinforcing_spec());
  const History h = make_history({{{0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}}});
  const auto exact = exact_posterior(model, h);
  ASSERT_EQ(exact.joint.size(), 2u);
  double dm1 = 1.0;
  for (int i = 0; i < 6; ++i) dm1 *= (50.0 + i) / (100.0 + i);
  EXPECT_NEAR(exact.joint[0], (1.0 / 12) / (1.0 / 12 + dm1), 1e-12);
  const auto init = [&](BayesAdaptiveGibbs& c, bn::Rng& rng) {
    return c.initialize(std::vector<bn::TwoSliceStructure>{model.required_structure(0)}, rng);
  };
  const int chains = 8, samples = 3000;
  const auto exact_chain =
      run_chains(model, h, exact, {}, chains, 20, samples, fbrl::testing::seed(43), init);
  // The paper's chain has no symmetry moves (the flip of s is a symmetry of this model: with
  // the moves, the chain's stationary law is neither the posterior nor the value below).
  const auto paper = run_chains(
      model, h, exact,
      {.parameters = ParameterUpdate::expected_counts, .symmetry_moves_per_iteration = 0}, chains,
      20, samples, fbrl::testing::seed(44), init);
  const double sd_exact = std::sqrt(exact_chain.variance[0]);
  const double sd_paper = std::sqrt(paper.variance[0]);
  // The Dirichlet-draw chain is within 5 sd of the truth ...
  EXPECT_NEAR(exact_chain.p[0], exact.joint[0], 5 * sd_exact + 1e-3);
  // ... the expected-CPT chain converges to the wrong answer 0.88143 (from its two-state
  // transition matrix above), more than 5 sd away from the posterior.
  EXPECT_NEAR(paper.p[0], 0.88143, 5 * sd_paper + 1e-3);
  EXPECT_GT(paper.p[0] - exact.joint[0], 5 * sd_paper);
}

// ---- reinvigorate() ---------------------------------------------------------------------

TEST(Reinvigorate, SerialAndParallelChainsGiveTheSameParticles) {
  const auto model = tiny_model();
  const History h = tiny_history();
  bn::Rng rng(fbrl::testing::seed(50));
  const auto current = model->sample_prior_particles(20, PriorGraphs::sample, rng);
  ReinvigorationOptions options;
  options.chains = 3;
  options.num_particles = 40;
  options.burn_in = 5;
  options.thinning = 2;
  options.draws_per_iteration = 1;
  bn::Rng r1(7), r2(7);
  options.parallel = false;
  const auto a = reinvigorate(*model, h, current, {}, options, r1);
  options.parallel = true;
  const auto b = reinvigorate(*model, h, current, {}, options, r2);
  ASSERT_EQ(a.status, ReinvigorationStatus::ok);
  ASSERT_EQ(a.particles.size(), 40u);
  ASSERT_EQ(b.particles.size(), 40u);
  EXPECT_EQ(a.iterations, 3 * 5 + 40 * 2);
  for (std::size_t i = 0; i < 40; ++i) {
    const auto& x = a.particles[i];
    const auto& y = b.particles[i];
    EXPECT_TRUE(std::equal(x.state().begin(), x.state().end(), y.state().begin()));
    for (int act = 0; act < 2; ++act) {
      EXPECT_EQ(x.graph(act), y.graph(act));
      EXPECT_TRUE(std::equal(x.counts(act).begin(), x.counts(act).end(), y.counts(act).begin(),
                             y.counts(act).end()));
    }
  }
  EXPECT_EQ(r1, r2);
}

TEST(Reinvigorate, ParticleIsLastStateGraphAndPriorPlusSequenceCounts) {
  const auto model = tiny_model();
  const History h = tiny_history();
  BayesAdaptiveGibbs chain(*model, h);
  bn::Rng rng(fbrl::testing::seed(51));
  ASSERT_TRUE(chain.initialize(required_graphs(*model), rng));
  for (int i = 0; i < 7; ++i) chain.iterate(rng);
  const auto x = chain.make_particle(rng);
  // The state is the last state of the last episode.
  const auto last = chain.states(1).back();
  EXPECT_EQ(x.state()[0] * 2 + x.state()[1], last);
  // The counts of o | look are prior(G) + the (s', real o) pairs of the sampled sequences.
  const auto& g = x.graph(0);
  bn::CountTable expected;
  model->prior_counts(0, 2, g.parents(2), expected);
  std::vector<int> node(5);
  for (int e = 0; e < h.num_episodes(); ++e) {
    const auto seq = chain.states(e);
    for (std::int64_t t = h.episode_begin(e); t < h.episode_end(e); ++t) {
      if (h.action(t) != 0) continue;
      const auto i = static_cast<std::size_t>(t - h.episode_begin(e));
      node = {seq[i] >> 1, seq[i] & 1, seq[i + 1] >> 1, seq[i + 1] & 1, h.observation(t)[0]};
      expected.add(g.parent_config(2, node), node[4]);
    }
  }
  const auto actual = model->table(x, 0, 2);
  for (int c = 0; c < expected.num_configs(); ++c) {
    for (int v = 0; v < 2; ++v) EXPECT_DOUBLE_EQ(actual.count(c, v), expected.count(c, v));
  }
  // Unlearned f1' | reset reads the known table.
  EXPECT_DOUBLE_EQ(model->count(x, 1, 1, 0, 0), 500.0);
}

// 2000 particles from 8 chains after 30 burn-in iterations, against the exact posterior over
// (graphs, current state). `design` is at least twice the design effect of the particles,
// measured over 100 independent runs: 1.7 for one draw per iteration unthinned, 1.1 with
// thinning 3 (the bound keeps 3.0), 4.05 with 4 draws per iteration (they share its graphs).
struct ReinvigorateCase {
  const char* name;
  int thinning;
  int draws;
  double design;
};

class ReinvigorateExactness : public ::testing::TestWithParam<ReinvigorateCase> {};

TEST_P(ReinvigorateExactness, ParticlesMatchTheExactPosterior) {
  const auto model = tiny_model();
  const History h = tiny_history();
  const auto& exact = fbrl::testing::cached_exact_posterior("tiny/plain", *model, h);
  bn::Rng rng(fbrl::testing::seed(52));
  const auto current = model->sample_prior_particles(10, PriorGraphs::sample, rng);
  ReinvigorationOptions options;
  options.chains = 8;
  options.num_particles = 2000;
  options.burn_in = 30;
  options.thinning = GetParam().thinning;
  options.draws_per_iteration = GetParam().draws;
  const auto r = reinvigorate(*model, h, current, {}, options, rng);
  ASSERT_EQ(r.particles.size(), 2000u);
  // 250 particles per chain: ceil(250 / draws) recorded iterations, `thinning` apart.
  const int recorded = (250 + GetParam().draws - 1) / GetParam().draws;
  EXPECT_EQ(r.iterations, 8 * (30 + recorded * GetParam().thinning));
  std::vector<double> hist(exact.joint.size(), 0.0);
  std::vector<int> sets;
  for (const auto& x : r.particles) {
    const int g = graph_set_index(exact.graph_sets, x);
    ASSERT_GE(g, 0);
    sets.push_back(g);
    hist[static_cast<std::size_t>(g) * 4 + x.state()[0] * 2 + x.state()[1]] += 1.0 / 2000;
  }
  // The particles of one iteration share its graphs (the first chain's 248 = 62 x 4 of them).
  const auto d = static_cast<std::size_t>(GetParam().draws);
  for (std::size_t i = 0; i + d <= 248; i += d) {
    for (std::size_t j = 1; j < d; ++j) EXPECT_EQ(sets[i + j], sets[i]) << i + j;
  }
  const double bound =
      fbrl::testing::design_effect_tv_bound(exact.joint, 2000.0, GetParam().design);
  EXPECT_LT(fbrl::testing::total_variation(hist, exact.joint), bound) << GetParam().name;
}

INSTANTIATE_TEST_SUITE_P(Tiny, ReinvigorateExactness,
                         ::testing::Values(ReinvigorateCase{"thinned", 3, 1, 3.0},
                                           ReinvigorateCase{"four_draws", 1, 4, 8.1}),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(Reinvigorate, RefusesBadOptions) {
  const auto model = tiny_model();
  const History h = tiny_history();
  bn::Rng rng(fbrl::testing::seed(53));
  const auto current = model->sample_prior_particles(10, PriorGraphs::sample, rng);
  ReinvigorationOptions options;
  options.draws_per_iteration = 0;
  EXPECT_THROW((void)reinvigorate(*model, h, current, {}, options, rng), InvalidArgument);
  options.draws_per_iteration = 1;
  options.thinning = 0;
  EXPECT_THROW((void)reinvigorate(*model, h, current, {}, options, rng), InvalidArgument);
}

TEST(Reinvigorate, ImpossibleHistoryIsReportedWithoutParticles) {
  const auto model = tiny_model({.zero_counts = true});
  // Under the zero-count prior a reset forces f0' = 1; o | reset is then either (1, 0) (with the
  // f0' parent: o = 1 impossible) or an improper all-zero row (one value only): o = 0 followed
  // by o = 1 is impossible under every graph.
  const History h = make_history({{{1, 0}, {1, 1}}});
  EXPECT_EQ(exact_posterior(*model, h).log_evidence, -INFINITY);
  bn::Rng rng(fbrl::testing::seed(53));
  const auto current = model->sample_prior_particles(8, PriorGraphs::sample, rng);
  ReinvigorationOptions options;
  options.chains = 2;
  const auto r = reinvigorate(*model, h, current, {}, options, rng);
  EXPECT_EQ(r.status, ReinvigorationStatus::impossible);
  EXPECT_TRUE(r.particles.empty());
}

TEST(BayesAdaptiveBelief, ReinvigorationRecoversWhenEveryParticleIsImpossible) {
  const auto model = tiny_model({.zero_counts = true});
  BayesAdaptiveBeliefOptions options;
  options.num_particles = 1000;
  options.prior_graphs = PriorGraphs::required;  // no particle has the f0' -> o edge of "look"
  options.reinvigoration.chains = 4;
  options.reinvigoration.burn_in = 30;
  options.reinvigoration.thinning = 3;
  options.reinvigoration.draws_per_iteration = 1;  // the design effect below assumes one draw
  BayesAdaptiveBelief belief(model, options);
  bn::Rng rng(fbrl::testing::seed(54));
  belief.reset(rng);
  const History h = tiny_history();
  BeliefUpdateResult first_look_one;
  for (int e = 0; e < h.num_episodes(); ++e) {
    belief.begin_episode(rng);
    for (std::int64_t t = h.episode_begin(e); t < h.episode_end(e); ++t) {
      const auto r = belief.update(h.action(t), h.percept(t), rng);
      if (e == 1 && t == h.episode_begin(e)) first_look_one = r;
    }
  }
  // (look, o = 1) was impossible for every particle: typed outcome, then reinvigoration.
  EXPECT_EQ(first_look_one.filter.status, UpdateStatus::all_weights_zero);
  EXPECT_TRUE(first_look_one.reinvigorated);
  EXPECT_GE(belief.num_reinvigorations(), 1u);
  // Whatever happened since, the belief now matches the exact posterior (which needs the edge).
  const auto exact = exact_posterior(*model, belief.history());
  std::vector<double> hist(exact.joint.size(), 0.0);
  const auto& f = belief.filter();
  for (std::size_t i = 0; i < f.size(); ++i) {
    const auto& x = f.particle(i);
    EXPECT_TRUE(x.graph(0).has_edge(2, 2));
    const int g = graph_set_index(exact.graph_sets, x);
    ASSERT_GE(g, 0);
    hist[static_cast<std::size_t>(g) * 4 + x.state()[0] * 2 + x.state()[1]] += f.weight(i);
  }
  // The particles are MCMC draws (thinning 3: variance at most twice a multinomial's, see
  // Reinvigorate.ParticlesMatchTheExactPosterior) reweighted by one update: the multinomial
  // variance at the effective sample size, doubled, with the mean + 5 sd bound.
  const double ess = f.effective_sample_size();
  double sum_s = 0.0, sum_s2 = 0.0;
  for (double p : exact.joint) {
    const double var = 2.0 * p * (1 - p) / ess;
    sum_s += std::sqrt(var);
    sum_s2 += var;
  }
  EXPECT_LT(fbrl::testing::total_variation(hist, exact.joint),
            0.5 * std::sqrt(2 / M_PI) * sum_s + 2.5 * std::sqrt((1 - 2 / M_PI) * sum_s2));
  for (double w : f.weights()) EXPECT_FALSE(std::isnan(w));
}

TEST(BayesAdaptiveBelief, ImpossibleHistoryLeavesAValidBelief) {
  const auto model = tiny_model({.zero_counts = true});
  BayesAdaptiveBelief belief(model, {.num_particles = 50});
  bn::Rng rng(fbrl::testing::seed(55));
  belief.reset(rng);
  belief.begin_episode(rng);
  const int o0 = 0, o1 = 1;
  (void)belief.update(1, Percept{std::span<const int>(&o0, 1)}, rng);
  const auto r = belief.update(1, Percept{std::span<const int>(&o1, 1)}, rng);
  EXPECT_EQ(r.filter.status, UpdateStatus::all_weights_zero);
  EXPECT_EQ(r.reinvigoration, ReinvigorationStatus::impossible);
  EXPECT_FALSE(r.reinvigorated);
  EXPECT_EQ(belief.filter().log_likelihood(), 0.0);  // reset so it is not retried every step
  for (double w : belief.filter().weights()) EXPECT_DOUBLE_EQ(w, 1.0 / 50);
  EXPECT_THROW((void)reinvigorate(*model, belief.history(), {}, {}, {}, rng), InvalidArgument);
}

}  // namespace
}  // namespace fbrl::inference
