// FBA-POMCP (fba_pomcp.hpp) and POMCP on a known factored model (factored_model.hpp): the exact
// undo of the in-place count increments, the three counts modes, and FBA-POMCP / BA-POMCP on an
// effectively known Tiger against POMCP on the true model and the exact optimum.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "exact_pomdp.hpp"
#include "fbrl/domains/collision_avoidance.hpp"
#include "fbrl/domains/gridworld.hpp"
#include "fbrl/domains/simulator.hpp"
#include "fbrl/domains/tabular.hpp"
#include "fbrl/domains/tiger.hpp"
#include "fbrl/inference/bayes_adaptive.hpp"
#include "fbrl/inference/reinvigoration.hpp"
#include "fbrl/planning/agents.hpp"
#include "fbrl/planning/ba_pomcp.hpp"
#include "fbrl/planning/factored_model.hpp"
#include "fbrl/planning/fba_pomcp.hpp"
#include "fbrl/planning/pomcp.hpp"
#include "fbrl_test.hpp"

namespace fbrl::planning {
namespace {

using inference::BayesAdaptiveBelief;
using inference::BayesAdaptiveModel;
using inference::BayesAdaptiveParticle;

static_assert(GenerativeModel<FbaModel>);
static_assert(HasEndSimulation<FbaModel>);
static_assert(HasRolloutStep<FbaModel>);
static_assert(kExactObservationKeys<FbaModel>);
static_assert(StateSampler<FbaRootSampler, FbaModel::State>);
static_assert(StateSampler<const FbaRootSampler, FbaModel::State>);
static_assert(GenerativeModel<FactoredModel>);
static_assert(HasRolloutStep<FactoredModel>);
static_assert(!HasEndSimulation<FactoredModel>);
static_assert(StateSampler<FactoredStateFilter, FactoredModel::State>);
static_assert(GenerativeModel<BaPomdp<FactoredFlatRewardTerminal>>);
static_assert(KnownRewardTerminal<FactoredFlatRewardTerminal>);

/// Every count and row total of every particle's counts blocks, as bit patterns (exact).
std::vector<std::uint64_t> snapshot(std::span<const BayesAdaptiveParticle> particles) {
  std::vector<std::uint64_t> out;
  for (const auto& p : particles) {
    for (int a = 0; a < p.num_actions(); ++a) {
      for (double x : p.counts(a)) out.push_back(std::bit_cast<std::uint64_t>(x));
    }
  }
  return out;
}

/// Which counts block every (particle, action) uses: sharing must not change either.
std::vector<const double*> identities(std::span<const BayesAdaptiveParticle> particles) {
  std::vector<const double*> out;
  for (const auto& p : particles) {
    for (int a = 0; a < p.num_actions(); ++a) out.push_back(p.counts(a).data());
  }
  return out;
}

/// A belief on `domain`'s structure prior that has seen `steps` real steps (random actions), so
/// particles hold data counts and share networks after resampling.
BayesAdaptiveBelief trained_belief(const domains::FactoredDomain& domain,
                                   std::shared_ptr<const BayesAdaptiveModel> model,
                                   std::size_t particles, int steps, bn::Rng& rng) {
  BayesAdaptiveBelief belief(std::move(model), {.num_particles = particles, .reinvigorate = false});
  belief.reset(rng);
  domains::DomainEnvironment env(domain);
  env.reset(rng);
  for (int t = 0; t < steps; ++t) {
    const int a = static_cast<int>(rng.below(static_cast<std::uint64_t>(domain.num_actions)));
    const domains::ObservedStep r = env.step(a, rng);
    belief.update(a, inference::Percept{env.observation(), r.reward, r.terminal}, rng);
    if (r.terminal) {
      env.reset(rng);
      belief.begin_episode(rng);
    }
  }
  return belief;
}

struct UndoCase {
  const char* name;
  domains::FactoredDomain domain;
};

std::vector<UndoCase> undo_cases() {
  std::vector<UndoCase> cases;
  // Fractional prior counts (10/3 x (0.6, 0.4)): x + 1 - 1 != x, only an exact restore passes.
  cases.push_back(
      {"factored tiger k=7", domains::make_factored_tiger({.k = 7, .prior_total = 10.0 / 3.0})});
  // Learned next-state nodes: rollouts increment too.
  cases.push_back({"gridworld N=3", domains::make_gridworld({.size = 3, .prior_total = 7.3})});
  cases.push_back(
      {"collision avoidance 4x3", domains::make_collision_avoidance({.width = 4, .height = 3})});
  return cases;
}

TEST(FbaPomcp, RandomSimulationsUndoEveryIncrementExactly) {
  bn::Rng rng(::fbrl::testing::seed(801));
  for (const UndoCase& c : undo_cases()) {
    SCOPED_TRACE(c.name);
    const auto bam = std::make_shared<const BayesAdaptiveModel>(
        bayes_adaptive_spec(c.domain, StructureKnowledge::structure_prior));
    BayesAdaptiveBelief belief = trained_belief(c.domain, bam, 40, 25, rng);
    const auto particles = belief.filter().particles();
    const std::vector<std::uint64_t> before = snapshot(particles);
    const std::vector<const double*> ids = identities(particles);

    const FbaModel model(bam, c.domain.reward, c.domain.terminal, c.domain.discount);
    const FbaRootSampler sampler(belief.filter());
    FbaModel::State st;
    const int n = bam->num_state_features();
    std::int64_t increments = 0;
    for (int sim = 0; sim < 300; ++sim) {
      sampler.sample(st, rng);
      // The learned cells this simulation touches must move: count them on the particle.
      const int steps = 1 + static_cast<int>(rng.below(30));
      std::int64_t expected = 0;
      for (int t = 0; t < steps; ++t) {
        const int a = static_cast<int>(rng.below(static_cast<std::uint64_t>(model.num_actions())));
        const bool full = rng.below(2) == 0;
        for (int j : bam->learned_outputs(a)) {
          if (full || j < n) ++expected;
        }
        if (full) {
          (void)model.step(st, a, rng);
        } else {
          (void)model.rollout_step(st, a, rng);
        }
      }
      ASSERT_EQ(static_cast<std::int64_t>(st.undo.size()), expected);
      increments += expected;
      if (expected > 0 && sim % 50 == 0) {
        EXPECT_NE(snapshot(particles), before);  // the increments really are in place
      }
      model.end_simulation(st);
      EXPECT_TRUE(st.undo.empty());
      if (sim % 25 == 0) {
        ASSERT_EQ(snapshot(particles), before) << "after simulation " << sim;
      }
    }
    EXPECT_GT(increments, 300);  // not vacuous (Factored Tiger: ~800)
    EXPECT_EQ(snapshot(particles), before);
    EXPECT_EQ(identities(particles), ids);  // nothing was cloned

    // A whole search (UCB descent, rollouts, tree growth) in every counts mode.
    for (FbaCounts mode : {FbaCounts::incremental, FbaCounts::frozen, FbaCounts::root_sample}) {
      SCOPED_TRACE(to_string(mode));
      const FbaModel m(bam, c.domain.reward, c.domain.terminal, c.domain.discount, {mode});
      Pomcp<FbaModel> planner(
          m, {.exploration = c.domain.reward_range, .max_depth = 15, .simulations = 1500});
      FbaRootSampler root(belief.filter());
      const SearchResult r = planner.search(root, rng);
      EXPECT_EQ(r.simulations, 1500);
      EXPECT_EQ(snapshot(particles), before);
      EXPECT_EQ(identities(particles), ids);
    }
  }
}

TEST(FbaPomcp, FrozenAndRootSampleNeverWrite) {
  bn::Rng rng(::fbrl::testing::seed(802));
  const auto d = domains::make_gridworld({.size = 3});
  const auto bam = std::make_shared<const BayesAdaptiveModel>(
      bayes_adaptive_spec(d, StructureKnowledge::structure_prior));
  BayesAdaptiveBelief belief = trained_belief(d, bam, 10, 10, rng);
  for (FbaCounts mode : {FbaCounts::frozen, FbaCounts::root_sample}) {
    const FbaModel m(bam, d.reward, d.terminal, d.discount, {mode});
    const FbaRootSampler sampler(belief.filter());
    const auto before = snapshot(belief.filter().particles());
    FbaModel::State st;
    sampler.sample(st, rng);
    for (int t = 0; t < 20; ++t) (void)m.step(st, static_cast<int>(rng.below(4)), rng);
    EXPECT_TRUE(st.undo.empty());
    EXPECT_EQ(snapshot(belief.filter().particles()), before);
    m.end_simulation(st);
  }
}

// The incremental step is the Bayes-adaptive (Polya urn) dynamics: on Tiger with prior counts
// (a, b) = (6, 4) on (correct, wrong), the probability that the second of two listens hears the
// tiger correctly is E[p] = 0.6 whatever the first did, but given that the first was correct it
// is (a + 1) / (a + b + 1) = 7/11; with frozen counts it stays 0.6; with root sampling (p drawn
// once from Beta(6, 4) per simulation) it is E[p^2] / E[p] = (a + 1) / (a + b + 1) as well.
// 20000 simulations: the standard error of a conditional frequency near 0.6 from ~12000 cases is
// 0.0045; the tolerance 0.025 is 5.5 sigma, and the two hypotheses (7/11 = 0.636 vs 0.6) are
// 8 sigma apart.
TEST(FbaPomcp, IncrementalAndRootSampleLearnWithinTheSimulation) {
  bn::Rng rng(::fbrl::testing::seed(803));
  const auto d = domains::make_tiger({.k = 0});  // p0 = 0.6, C = 10
  const auto bam = std::make_shared<const BayesAdaptiveModel>(
      bayes_adaptive_spec(d, StructureKnowledge::true_structure));
  inference::BayesAdaptiveFilter filter{inference::BayesAdaptivePropagator(bam)};
  filter.assign(bam->sample_prior_particles(1, inference::PriorGraphs::required, rng));
  const FbaRootSampler sampler(filter);
  for (FbaCounts mode : {FbaCounts::incremental, FbaCounts::frozen, FbaCounts::root_sample}) {
    SCOPED_TRACE(to_string(mode));
    const FbaModel m(bam, d.reward, d.terminal, d.discount, {mode});
    FbaModel::State st;
    int first_correct = 0;
    int both_correct = 0;
    for (int sim = 0; sim < 20000; ++sim) {
      sampler.sample(st, rng);
      const int tiger = st.values[0];
      const bool c1 = m.step(st, domains::tiger::kListen, rng).observation == tiger;
      const bool c2 = m.step(st, domains::tiger::kListen, rng).observation == tiger;
      m.end_simulation(st);
      if (c1) {
        ++first_correct;
        if (c2) ++both_correct;
      }
    }
    const double conditional = static_cast<double>(both_correct) / first_correct;
    const double want = mode == FbaCounts::frozen ? 0.6 : 7.0 / 11.0;
    EXPECT_NEAR(conditional, want, 0.025);
    EXPECT_NEAR(first_correct / 20000.0, 0.6, 0.02);  // 5.8 sigma of a binomial(20000, 0.6)
  }
}

// ---- Effectively known Tiger: BA-POMCP and FBA-POMCP choose what POMCP chooses ----------

testing::FlatPomdp exact_tiger(double discount) {
  testing::FlatPomdp m;
  m.num_states = 2;
  m.num_actions = 3;
  m.num_observations = 2;
  m.discount = discount;
  m.transition = [](int s, int a, int s2) { return a == 2 ? (s == s2 ? 1.0 : 0.0) : 0.5; };
  m.observation = [](int a, int s2, int o) { return a != 2 ? 0.5 : (o == s2 ? 0.85 : 0.15); };
  m.reward = [](int s, int a, int) { return a == 2 ? -1.0 : (a == s ? -100.0 : 10.0); };
  m.terminal_action = [](int a) { return a != 2; };
  return m;
}

/// Tiger's state belief P(tiger right) = p as a root sampler for the true factored model.
struct TigerStateBelief {
  double p_right = 0.5;
  int nodes = 3;
  void sample(FactoredModel::State& out, bn::Rng& rng) const {
    out.values.assign(static_cast<std::size_t>(nodes), 0);
    out.values[0] = rng.uniform() < p_right ? 1 : 0;
  }
};

struct Picks {
  int optimal = 0;
  double value_sum = 0.0;  // Q(root, optimal action) summed over searches
  double value_sq_sum = 0.0;
  void add(const SearchResult& r, int best) {
    if (r.action == best) ++optimal;
    const double q = r.values[static_cast<std::size_t>(best)];
    value_sum += q;
    value_sq_sum += q * q;
  }
};

// With prior counts of 10^7 per row the Bayes-adaptive models are the true model for every
// practical purpose (one simulation moves a probability by < 10^-6). At four beliefs where the
// depth-4 optimum is not tied (gaps >= 1.4, checked against the exact values), each of POMCP
// (true model), FBA-POMCP and BA-POMCP runs R = 8 independent searches of 3000 simulations.
// Bounds: (1) each planner picks the exact optimum in >= 7 of 8 searches (POMCP on the true
// model does so in 8 of 8 here; if a planner's per-search success probability were 0.97, the
// chance of <= 6 successes in 8 would be 0.022); (2) the mean root value of the optimal action
// of FBA-POMCP and of BA-POMCP is within 5 standard errors (from the searches' sample
// variances, plus 0.05 for the 10^-6-level model differences) of POMCP's.
TEST(FbaPomcp, EffectivelyKnownModelChoosesLikePomcpOnTheTruth) {
  bn::Rng rng(::fbrl::testing::seed(804));
  const domains::TigerParams params{
      .k = 0, .prior_correct = 0.85, .prior_total = 1e7, .known_count = 1e7};
  const auto d = domains::make_tiger(params);
  constexpr int kDepth = 4;
  constexpr int kRuns = 8;
  const PomcpOptions opts{.exploration = 110.0, .max_depth = kDepth, .simulations = 3000};

  const FactoredModel truth(factored_model_spec(d));
  const auto bam = std::make_shared<const BayesAdaptiveModel>(
      bayes_adaptive_spec(d, StructureKnowledge::true_structure));
  const FbaModel fba(bam, d.reward, d.terminal, d.discount);
  const TabularCounts counts = tabular_counts_from(domains::make_tabular_prior(d));
  const BaPomdp<FactoredFlatRewardTerminal> ba(
      2, 3, 2, d.discount, FactoredFlatRewardTerminal(d.state_space, d.reward, d.terminal));

  const auto oracle = exact_tiger(d.discount);
  for (double p_right : {0.5, 0.15, 0.0055, 0.9945}) {
    SCOPED_TRACE(p_right);
    const auto q = testing::exact_q(oracle, {1.0 - p_right, p_right}, kDepth);
    int best = 0;
    for (int a = 1; a < 3; ++a) {
      if (q[a] > q[best]) best = a;
    }
    for (int a = 0; a < 3; ++a) {
      if (a != best) {
        ASSERT_GT(q[best] - q[a], 1.0);  // not tied
      }
    }

    // FBA: two particles (tiger left, tiger right) weighted by the belief.
    inference::BayesAdaptiveFilter filter{inference::BayesAdaptivePropagator(bam)};
    auto particles = bam->sample_prior_particles(2, inference::PriorGraphs::required, rng);
    particles[0].mutable_state()[0] = 0;
    particles[1].mutable_state()[0] = 1;
    filter.assign(std::move(particles));
    const double weights[] = {1.0 - p_right, p_right};
    filter.set_weights(weights);
    // BA: the same two states with the flat prior.
    std::vector<BaParticle> ba_particles{BaParticle{0, counts}, BaParticle{1, counts}};

    Picks pomcp_picks, fba_picks, ba_picks;
    for (int run = 0; run < kRuns; ++run) {
      Pomcp<FactoredModel> p1(truth, opts);
      TigerStateBelief b1{p_right, truth.num_nodes()};
      pomcp_picks.add(p1.search(b1, rng), best);

      Pomcp<FbaModel> p2(fba, opts);
      FbaRootSampler b2(filter);
      fba_picks.add(p2.search(b2, rng), best);

      Pomcp<BaPomdp<FactoredFlatRewardTerminal>> p3(ba, opts);
      BaParticleSampler b3(ba_particles, weights);
      ba_picks.add(p3.search(b3, rng), best);
    }
    EXPECT_GE(pomcp_picks.optimal, kRuns - 1);
    EXPECT_GE(fba_picks.optimal, kRuns - 1);
    EXPECT_GE(ba_picks.optimal, kRuns - 1);

    auto mean = [](const Picks& p) { return p.value_sum / kRuns; };
    auto var = [&](const Picks& p) {
      const double m = mean(p);
      return std::max(0.0, (p.value_sq_sum - kRuns * m * m) / (kRuns - 1));
    };
    for (const Picks* other : {&fba_picks, &ba_picks}) {
      const double se = std::sqrt((var(pomcp_picks) + var(*other)) / kRuns);
      EXPECT_NEAR(mean(*other), mean(pomcp_picks), 5.0 * se + 0.05);
    }
  }
}

TEST(FactoredModel, StepsAndLikelihoodsFollowTheTrueNetworks) {
  bn::Rng rng(::fbrl::testing::seed(805));
  const auto d = domains::make_tiger({.k = 2});
  const FactoredModel m(factored_model_spec(d));
  EXPECT_EQ(m.num_actions(), 3);
  EXPECT_EQ(m.num_nodes(), 2 * 3 + 1);
  EXPECT_EQ(m.num_observations(), 2);
  FactoredModel::State s = m.make_state();
  m.sample_start(s, rng);
  s.values[0] = 1;  // tiger right
  const std::vector<int> features(s.values.begin() + 1, s.values.begin() + 3);
  int correct = 0;
  for (int i = 0; i < 4000; ++i) {
    const auto r = m.step(s, domains::tiger::kListen, rng);
    EXPECT_EQ(r.reward, -1.0);
    EXPECT_FALSE(r.terminal);
    EXPECT_EQ(s.values[0], 1);  // listening changes nothing
    if (r.observation == 1) ++correct;
  }
  EXPECT_NEAR(correct / 4000.0, 0.85, 0.03);  // 5.3 sigma of a binomial(4000, 0.85)
  EXPECT_EQ(std::vector<int>(s.values.begin() + 1, s.values.begin() + 3), features);
  const auto r = m.rollout_step(s, domains::tiger::kOpenRight, rng);
  EXPECT_EQ(r.reward, -100.0);
  EXPECT_TRUE(r.terminal);
  // P(hear right | tiger' right) under listen.
  std::vector<int> v(7, 0);
  v[3] = 1;  // tiger' (node n + 0)
  v[6] = 1;  // hear right
  EXPECT_NEAR(m.observation_likelihood(domains::tiger::kListen, v), 0.85, 1e-12);
  std::vector<int> o(1);
  m.decode_observation(1, o);
  EXPECT_EQ(o[0], 1);
  EXPECT_THROW(m.decode_observation(2, o), InvalidArgument);

  FactoredModelSpec bad = factored_model_spec(d);
  bad.reward = nullptr;
  EXPECT_THROW(FactoredModel{std::move(bad)}, InvalidArgument);
  FactoredModelSpec bad2 = factored_model_spec(d);
  bad2.dynamics.clear();
  EXPECT_THROW(FactoredModel{std::move(bad2)}, InvalidArgument);
}

TEST(FbaPomcp, CountsModeNames) {
  for (FbaCounts c : {FbaCounts::incremental, FbaCounts::frozen, FbaCounts::root_sample}) {
    EXPECT_EQ(parse_fba_counts(to_string(c)), c);
  }
  EXPECT_EQ(parse_fba_counts("root_sample"), FbaCounts::root_sample);
  EXPECT_THROW((void)parse_fba_counts("sometimes"), InvalidArgument);
}

TEST(FbaPomcp, KnowsStructureSpecFixesTheTrueGraph) {
  const auto d = domains::make_factored_tiger({.k = 3});
  const auto spec = bayes_adaptive_spec(d, StructureKnowledge::true_structure);
  const BayesAdaptiveModel bam(spec);
  EXPECT_TRUE(bam.actions_with_candidates().empty());
  for (int a = 0; a < d.num_actions; ++a) {
    EXPECT_EQ(bam.required_structure(a), d.true_structure[a]) << a;
  }
  const auto prior = bayes_adaptive_spec(d, StructureKnowledge::structure_prior);
  const BayesAdaptiveModel bam2(prior);
  EXPECT_FALSE(bam2.actions_with_candidates().empty());
}

}  // namespace
}  // namespace fbrl::planning
