// Tests of the factored Bayes-adaptive particle, its copy-on-write storage and the
// importance-sampling step, against the exact posterior of tiny problems.
#include "fbrl/inference/bayes_adaptive.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "exact_posterior.hpp"
#include "fbrl/bn/error.hpp"
#include "fbrl_test.hpp"

namespace fbrl::inference {
namespace {

using fbrl::testing::exact_posterior;
using fbrl::testing::graph_set_index;
using fbrl::testing::tiny_history;
using fbrl::testing::tiny_spec;
using fbrl::testing::TinyOptions;

std::shared_ptr<const BayesAdaptiveModel> tiny_model(const TinyOptions& options = {}) {
  return std::make_shared<const BayesAdaptiveModel>(tiny_spec(options));
}

/// Runs the importance-sampling filter over a history (a new episode resets every state) and
/// returns the weighted histogram over (graph set, current state).
std::vector<double> run_filter(const std::shared_ptr<const BayesAdaptiveModel>& model,
                               const History& h, const fbrl::testing::ExactPosterior& exact,
                               std::size_t n, bn::Rng& rng, UpdateStatus* last_status = nullptr) {
  BayesAdaptiveFilter filter{BayesAdaptivePropagator(model)};
  filter.assign(model->sample_prior_particles(n, PriorGraphs::sample, rng));
  for (int e = 0; e < h.num_episodes(); ++e) {
    for (auto& x : filter.mutable_particles()) model->reset_state(x, rng);
    for (std::int64_t t = h.episode_begin(e); t < h.episode_end(e); ++t) {
      const auto r = filter.update(h.action(t), h.percept(t), rng);
      if (last_status) *last_status = r.status;
    }
  }
  std::vector<double> hist(exact.joint.size(), 0.0);
  const int S = exact.num_states;
  for (std::size_t i = 0; i < filter.size(); ++i) {
    const auto& x = filter.particle(i);
    const int g = graph_set_index(exact.graph_sets, x);
    EXPECT_GE(g, 0);
    const int s = x.state()[0] * 2 + x.state()[1];
    hist[static_cast<std::size_t>(g) * S + s] += filter.weight(i);
  }
  return hist;
}

// ---- The spec --------------------------------------------------------------------------

TEST(BayesAdaptiveSpec, RejectsForbiddenEdgeClasses) {
  auto spec = tiny_spec();
  spec.structure_prior[0].set_edge_probability(4, 0, 0.5);  // o -> f0'
  EXPECT_THROW(BayesAdaptiveModel{spec}, InvalidArgument);
  spec = tiny_spec();
  spec.structure_prior[0].set_edge_probability(0, 2, 0.5);  // f0 (slice t) -> o
  EXPECT_THROW(BayesAdaptiveModel{spec}, InvalidArgument);
  spec = tiny_spec();
  spec.structure_prior[1].set_edge_probability(0, 1, 0.5);  // candidate into unlearned f1'|a1
  EXPECT_THROW(BayesAdaptiveModel{spec}, InvalidArgument);
  spec = tiny_spec();
  spec.prior_counts = nullptr;
  EXPECT_THROW(BayesAdaptiveModel{spec}, InvalidArgument);
  spec = tiny_spec();
  spec.start = bn::Network(bn::TwoSliceStructure({}, {2, 3}));
  EXPECT_THROW(BayesAdaptiveModel{spec}, InvalidArgument);
  spec = tiny_spec();
  spec.learned = {{true}};
  EXPECT_THROW(BayesAdaptiveModel{spec}, InvalidArgument);
}

TEST(BayesAdaptiveSpec, PriorCountsAreCheckedAndStructuresDrawnFromThePrior) {
  const auto model = tiny_model();
  EXPECT_EQ(model->num_nodes(), 5);
  EXPECT_EQ(model->learned_outputs(1).size(), 2u);
  EXPECT_FALSE(model->is_learned(1, 1));
  ASSERT_EQ(model->actions_with_candidates().size(), 2u);
  bn::CountTable t;
  const std::vector<int> parents{2, 3};
  model->prior_counts(0, 2, parents, t);
  EXPECT_EQ(t.num_configs(), 4);
  EXPECT_DOUBLE_EQ(t.count(2, 1), 3.0);  // f0' = 1: counts (1, 3)

  // Edge frequencies of sample_structure follow the candidate probabilities: 4000 draws,
  // 5-sigma binomial bounds.
  bn::Rng rng(fbrl::testing::seed(11));
  int f0_f1 = 0, f1_o = 0;
  const int draws = 4000;
  for (int i = 0; i < draws; ++i) {
    const auto g = model->sample_structure(0, rng);
    f0_f1 += g.has_edge(0, 1) ? 1 : 0;
    f1_o += g.has_edge(3, 2) ? 1 : 0;
    EXPECT_TRUE(g.has_edge(0, 0));
  }
  EXPECT_NEAR(f0_f1 / double(draws), 0.5, 5 * std::sqrt(0.25 / draws));
  EXPECT_NEAR(f1_o / double(draws), 0.4, 5 * std::sqrt(0.24 / draws));

  auto spec = tiny_spec();
  spec.prior_counts = [](int, int, std::span<const int>, bn::CountTable& out) {
    out = bn::CountTable(7, 2);  // wrong shape
  };
  EXPECT_THROW(BayesAdaptiveModel{spec}, InvalidArgument);
}

// ---- Copy-on-write storage -------------------------------------------------------------

TEST(SharedCounts, CopiesShareAndMutateClonesIntoThePool) {
  const auto model = tiny_model();
  auto pool = model->pool();
  const auto graph = model->action_graph(0, model->required_structure(0));
  // The interned graph is shared.
  EXPECT_EQ(graph.get(), model->action_graph(0, model->required_structure(0)).get());
  // Layout: f0' | f0 (2 x 2 + 2), f1' | f1 (2 x 2 + 2), o | {} (1 x 2 + 1).
  ASSERT_EQ(graph->block_size(), 15u);
  SharedCounts a(graph, graph->prior_block(), pool);
  SharedCounts b = a;
  EXPECT_EQ(a.use_count(), 2u);
  EXPECT_TRUE(a.shares_with(b));
  const auto mine = b.mutate();  // clones
  EXPECT_FALSE(a.shares_with(b));
  EXPECT_EQ(a.use_count(), 1u);
  mine[0] += 1.0;
  EXPECT_DOUBLE_EQ(a.counts()[0], 4.0);
  EXPECT_DOUBLE_EQ(b.counts()[0], 5.0);
  const std::size_t created = pool->num_created();
  b.reset();  // back to the pool
  EXPECT_EQ(pool->num_free(), 1u);
  SharedCounts c = a;
  (void)c.mutate();  // reuses the freed node
  EXPECT_EQ(pool->num_created(), created);
  EXPECT_EQ(pool->num_free(), 0u);
  // Unique handles mutate in place.
  const double* before = a.mutate().data();
  EXPECT_EQ(before, a.mutate().data());
  EXPECT_THROW(SharedCounts(graph, std::vector<double>(3), pool), InvalidArgument);
  // The pool outlives the caller's last reference through its nodes.
  std::weak_ptr<CountsPool> weak = pool;
  pool.reset();
  EXPECT_FALSE(weak.expired());
}

TEST(SharedCounts, BuffersComeInPowerOfTwoClasses) {
  EXPECT_EQ(CountsPool::class_capacity(0), 8u);
  EXPECT_EQ(CountsPool::class_capacity(1), 8u);
  EXPECT_EQ(CountsPool::class_capacity(8), 8u);
  EXPECT_EQ(CountsPool::class_capacity(9), 16u);
  EXPECT_EQ(CountsPool::class_capacity(15), 16u);
  EXPECT_EQ(CountsPool::class_capacity(1025), 2048u);
}

TEST(SharedCounts, NodesOutliveTheModelAndItsPool) {
  SharedCounts kept;
  std::weak_ptr<CountsPool> weak;
  {
    const auto model = tiny_model();
    weak = model->pool();
    const auto graph = model->action_graph(0, model->required_structure(0));
    kept = SharedCounts(graph, graph->prior_block(), model->pool());
    SharedCounts other = kept;
    other.mutate()[0] += 1.0;  // a second node, returned to the pool below
  }
  // No owner of the pool is left but the nodes still out: it lives on for them.
  EXPECT_TRUE(weak.expired());
  SharedCounts copy = kept;
  copy.mutate()[0] += 2.0;  // clones through the orphaned pool (its free node)
  EXPECT_DOUBLE_EQ(copy.counts()[0], kept.counts()[0] + 2.0);
  copy.reset();
  kept.reset();  // the last node back: the pool deletes itself (the sanitizer build checks it)
  EXPECT_FALSE(static_cast<bool>(kept));
}

TEST(SharedCounts, NetworkViewRoundTrips) {
  const auto model = tiny_model();
  bn::Rng rng(fbrl::testing::seed(10));
  auto x = model->sample_prior_particles(1, PriorGraphs::sample, rng)[0];
  std::vector<bn::Network> nets;
  for (int a = 0; a < model->num_actions(); ++a) {
    nets.push_back(model->network(x, a));
    EXPECT_EQ(nets.back().structure(), x.graph(a));
    for (int j = 0; j < model->num_outputs(); ++j) {
      EXPECT_EQ(nets.back().table(j), model->prior_network(a, x.graph(a)).table(j))
          << a << " " << j;
    }
  }
  const auto y = model->make_particle(nets);
  for (int a = 0; a < model->num_actions(); ++a) {
    EXPECT_EQ(y.graph(a), x.graph(a));
    const auto cx = x.counts(a), cy = y.counts(a);
    EXPECT_TRUE(std::equal(cx.begin(), cx.end(), cy.begin(), cy.end()));
  }
  // A network whose unlearned output has other parents is rejected.
  auto bad = nets;
  bad[1].set_parents(1, {0});
  EXPECT_THROW((void)model->make_particle(bad), InvalidArgument);
}

// ---- The importance-sampling step -------------------------------------------------------

TEST(BayesAdaptivePropagate, WeighsWithCountsBeforeTheUpdateAndCountsTheRealObservation) {
  const auto model = tiny_model();
  std::vector<bn::TwoSliceStructure> graphs{model->required_structure(0),
                                            model->required_structure(1)};
  graphs[0].set_parents(2, {2});  // o | look has parent f0'
  auto x = model->make_prior_particle(graphs);
  x.mutable_state()[0] = 1;
  x.mutable_state()[1] = 0;
  auto copy = x;  // shares every network
  bn::Rng rng(fbrl::testing::seed(12));
  const int o = 0;
  const double w = model->propagate(x, 0, Percept{std::span<const int>(&o, 1)}, rng);
  const auto values = x.node_values();
  const int f0_next = values[2];
  // Prior o | f0': f0' = 0 -> (3, 1), f0' = 1 -> (1, 3); the weight is the expected CPT entry.
  EXPECT_DOUBLE_EQ(w, f0_next == 0 ? 0.75 : 0.25);
  // The REAL observation was counted in the row of the NEXT state's f0'.
  EXPECT_DOUBLE_EQ(model->count(x, 0, 2, f0_next, 0), f0_next == 0 ? 4.0 : 2.0);
  EXPECT_DOUBLE_EQ(model->total(x, 0, 2, f0_next), 5.0);
  EXPECT_EQ(model->table(x, 0, 2).total(f0_next), 5.0);
  // The transition was counted in f0' | f0 = 1 (prior (1, 4)) and the state moved.
  EXPECT_DOUBLE_EQ(model->total(x, 0, 0, 1), 6.0);
  EXPECT_EQ(x.state()[0], f0_next);
  EXPECT_EQ(x.state()[1], values[3]);
  // The copy was not touched (copy-on-write), and the unused action is still shared.
  EXPECT_DOUBLE_EQ(model->total(copy, 0, 2, f0_next), 4.0);
  EXPECT_TRUE(x.shared_counts(1).shares_with(copy.shared_counts(1)));
  EXPECT_FALSE(x.shared_counts(0).shares_with(copy.shared_counts(0)));
  // Unlearned outputs read the known tables.
  EXPECT_DOUBLE_EQ(model->count(x, 1, 1, 0, 0), 500.0);
}

TEST(BayesAdaptivePropagate, ZeroWeightLeavesCountsAndSharingAlone) {
  const auto model = tiny_model({.zero_counts = true});
  // Under this prior o = 1 is impossible for "look" when o has no f0' parent.
  const auto x0 = model->make_prior_particle(std::vector<bn::TwoSliceStructure>{
      model->required_structure(0), model->required_structure(1)});
  auto x = x0;
  bn::Rng rng(fbrl::testing::seed(13));
  const int o = 1;
  EXPECT_EQ(model->propagate(x, 0, Percept{std::span<const int>(&o, 1)}, rng), 0.0);
  EXPECT_TRUE(x.shared_counts(0).shares_with(x0.shared_counts(0)));
  EXPECT_THROW((void)model->propagate(x, 0, Percept{}, rng), InvalidArgument);
}

TEST(BayesAdaptiveSteps, LoggedIncrementsUndoBitForBit) {
  auto spec = tiny_spec();
  const auto base = spec.prior_counts;
  spec.prior_counts = [base](int a, int j, std::span<const int> ps, bn::CountTable& out) {
    base(a, j, ps, out);
    for (int c = 0; c < out.num_configs(); ++c) out.set(c, 0, out.count(c, 0) + 0.1);  // x.1
  };
  const BayesAdaptiveModel model(spec);
  bn::Rng rng(fbrl::testing::seed(14));
  auto x = model.sample_prior_particles(1, PriorGraphs::sample, rng)[0];
  const auto copy = x;
  const std::vector<double> before(x.counts(0).begin(), x.counts(0).end());
  // The reference samples first and counts after, on a block of its own (cloned here, before
  // sample_counted writes into the block x shares with `copy`).
  auto reference = x;
  (void)reference.mutable_counts(0);
  std::vector<CountsUndo> log;
  for (int step = 0; step < 50; ++step) {
    auto v = x.node_values();
    auto w = reference.node_values();
    bn::Rng same = rng;
    model.sample_counted(x, 0, v, rng, true, log);
    model.sample_next_state(reference, 0, w, same);
    model.sample_observation(reference, 0, w, same);
    model.add_counts(reference.action_graph(0), reference.mutable_counts(0), w);
    ASSERT_TRUE(std::equal(v.begin(), v.end(), w.begin())) << "step " << step;
    for (int i = 0; i < 2; ++i) v[i] = v[2 + i];
    for (int i = 0; i < 2; ++i) w[i] = w[2 + i];
  }
  EXPECT_EQ(log.size(), 150u);
  const auto counted = x.counts(0);
  const auto added = reference.counts(0);
  for (std::size_t i = 0; i < counted.size(); ++i) EXPECT_EQ(counted[i], added[i]) << i;
  BayesAdaptiveModel::undo_counts(log);
  EXPECT_TRUE(log.empty());
  const auto after = x.counts(0);
  for (std::size_t i = 0; i < before.size(); ++i) EXPECT_EQ(after[i], before[i]) << i;  // exact
  EXPECT_TRUE(x.shared_counts(0).shares_with(copy.shared_counts(0)));
}

TEST(BayesAdaptiveSteps, SampledStepsFollowTheExpectedModel) {
  const auto model = tiny_model();
  std::vector<bn::TwoSliceStructure> graphs{model->required_structure(0),
                                            model->required_structure(1)};
  graphs[0].set_parents(2, {2, 3});
  graphs[0].set_parents(1, {0, 1});
  auto x = model->make_prior_particle(graphs);
  const bn::Network net = model->network(x, 0);
  bn::Rng rng(fbrl::testing::seed(15));
  // From s = (1, 0): frequencies of (s', o) against the network's probabilities; 40000 draws,
  // TV within mean + 5 sd of a multinomial over the 8 outcomes.
  const int draws = 40000;
  std::vector<double> freq(8, 0.0);
  std::vector<int> v(5);
  for (int d = 0; d < draws; ++d) {
    v[0] = 1;
    v[1] = 0;
    model->sample_next_state(x, 0, v, rng);
    model->sample_observation(x, 0, v, rng);
    freq[v[2] * 4 + v[3] * 2 + v[4]] += 1.0 / draws;
  }
  double tv = 0.0, sum_s = 0.0, sum_s2 = 0.0;
  for (int k = 0; k < 8; ++k) {
    v = {1, 0, k >> 2, (k >> 1) & 1, k & 1};
    const double p = net.probability(v);
    EXPECT_NEAR(model->observation_probability(x, 0, v) * net.table(0).expected(1, v[2]) *
                    net.table(1).expected(net.structure().parent_config(1, v), v[3]),
                p, 1e-15);
    tv += 0.5 * std::abs(freq[k] - p);
    sum_s += std::sqrt(p * (1 - p) / draws);
    sum_s2 += p * (1 - p) / draws;
  }
  EXPECT_LT(tv, 0.5 * std::sqrt(2 / M_PI) * sum_s + 2.5 * std::sqrt((1 - 2 / M_PI) * sum_s2));
}

// ---- The filter against the exact posterior ---------------------------------------------

// The design effects (variance of a filter's cell estimates over that of independent draws)
// were measured over 150 independent runs of each case with 6000 particles: 4.2 (plain), 12.2
// (evidence: fewer particles survive each step), 13.3 (zero counts), 2.2 (empty episodes). The
// tests use twice that.
struct FilterCase {
  const char* name;
  TinyOptions options;
  double design;
};

class FilterExactness : public ::testing::TestWithParam<FilterCase> {};

TEST_P(FilterExactness, MatchesTheExactPosteriorInTotalVariation) {
  const auto model = tiny_model(GetParam().options);
  const History h = tiny_history();
  const auto& exact =
      fbrl::testing::cached_exact_posterior(std::string("tiny/") + GetParam().name, *model, h);
  ASSERT_TRUE(std::isfinite(exact.log_evidence));
  bn::Rng rng(fbrl::testing::seed(20));
  const std::size_t n = 6000;
  const auto hist = run_filter(model, h, exact, n, rng);
  const double tv = fbrl::testing::total_variation(hist, exact.joint);
  const double bound =
      fbrl::testing::design_effect_tv_bound(exact.joint, double(n), GetParam().design);
  EXPECT_LT(tv, bound) << GetParam().name;
  RecordProperty("tv", std::to_string(tv));
  RecordProperty("bound", std::to_string(bound));
}

INSTANTIATE_TEST_SUITE_P(Tiny, FilterExactness,
                         ::testing::Values(FilterCase{"plain", {}, 8.4},
                                           FilterCase{"evidence", {.evidence = true}, 24.4},
                                           FilterCase{"zero_counts", {.zero_counts = true}, 26.6}),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(FilterExactness, HistoryWithEmptyEpisodes) {
  const auto model = tiny_model();
  // An empty episode in the middle and an empty current episode: the current state is a start
  // draw, independent of the graph.
  const History h = fbrl::testing::make_history({{{0, 1}, {1, 0}}, {}, {{0, 0}, {0, 1}}, {}});
  const auto& exact = fbrl::testing::cached_exact_posterior("tiny/empty-episodes", *model, h);
  bn::Rng rng(fbrl::testing::seed(21));
  const std::size_t n = 6000;
  const auto hist = run_filter(model, h, exact, n, rng);
  EXPECT_LT(fbrl::testing::total_variation(hist, exact.joint),
            fbrl::testing::design_effect_tv_bound(exact.joint, double(n), 4.4));
}

TEST(FilterDegenerate, ObservationImpossibleUnderEveryParticleIsTypedNotNaN) {
  const auto model = tiny_model({.zero_counts = true});
  bn::Rng rng(fbrl::testing::seed(22));
  BayesAdaptiveFilter filter{BayesAdaptivePropagator(model)};
  // Every particle without the f0' -> o edge under "look": o = 1 has probability 0.
  filter.assign(model->sample_prior_particles(50, PriorGraphs::required, rng));
  const int o = 1;
  const auto r = filter.update(0, Percept{std::span<const int>(&o, 1)}, rng);
  EXPECT_EQ(r.status, UpdateStatus::all_weights_zero);
  EXPECT_EQ(r.log_likelihood, -INFINITY);
  for (double w : filter.weights()) EXPECT_DOUBLE_EQ(w, 1.0 / 50);
  EXPECT_LT(filter.log_likelihood(), -10.0);  // the reinvigoration trigger fires
}

// ---- Resampled copies sharing their new counts (the update's memo) -----------------------

/// The propagator without a session: every copy that resampling made clones its own counts.
struct PlainPropagator {
  std::shared_ptr<const BayesAdaptiveModel> model;
  double operator()(BayesAdaptiveParticle& x, const int& a, const Percept& p, bn::Rng& rng) const {
    return model->propagate(x, a, p, rng);
  }
};

std::size_t distinct_blocks(std::span<const BayesAdaptiveParticle> particles, int action) {
  std::vector<const void*> ids;
  for (const auto& x : particles) ids.push_back(x.shared_counts(action).id());
  std::sort(ids.begin(), ids.end());
  return static_cast<std::size_t>(std::unique(ids.begin(), ids.end()) - ids.begin());
}

class FilterMemo : public ::testing::TestWithParam<std::size_t> {};

// The memo may only change which blocks hold the counts, never the counts: the filter with
// sessions must match the plain one bit for bit (states, weights, every count of every
// particle) after every update, while holding fewer distinct blocks. Run serially and in
// parallel blocks (the parameter).
TEST_P(FilterMemo, SharesBlocksAndChangesNothingElse) {
  const auto model = tiny_model();
  ParticleFilterOptions options;
  options.parallel_block = GetParam();
  BayesAdaptiveFilter with_memo{BayesAdaptivePropagator(model), options};
  ParticleFilter<BayesAdaptiveParticle, PlainPropagator> plain{PlainPropagator{model}, options};
  bn::Rng prior_a(fbrl::testing::seed(30)), prior_b(fbrl::testing::seed(30));
  with_memo.assign(model->sample_prior_particles(300, PriorGraphs::sample, prior_a));
  plain.assign(model->sample_prior_particles(300, PriorGraphs::sample, prior_b));
  bn::Rng rng_a(fbrl::testing::seed(31)), rng_b(fbrl::testing::seed(31));
  const History h = tiny_history();
  std::size_t fewer = 0, shared_steps = 0, updates = 0;
  for (int round = 0; round < 20; ++round) {
    for (int e = 0; e < h.num_episodes(); ++e) {
      for (auto& x : with_memo.mutable_particles()) model->reset_state(x, rng_a);
      for (auto& x : plain.mutable_particles()) model->reset_state(x, rng_b);
      for (std::int64_t t = h.episode_begin(e); t < h.episode_end(e); ++t) {
        const auto ra = with_memo.update(h.action(t), h.percept(t), rng_a);
        const auto rb = plain.update(h.action(t), h.percept(t), rng_b);
        ASSERT_EQ(ra.log_likelihood, rb.log_likelihood);
        ++updates;
        for (std::size_t i = 0; i < plain.size(); ++i) {
          const auto& x = with_memo.particle(i);
          const auto& y = plain.particle(i);
          ASSERT_EQ(with_memo.weight(i), plain.weight(i));
          ASSERT_TRUE(std::ranges::equal(x.node_values(), y.node_values()));
          for (int a = 0; a < model->num_actions(); ++a) {
            ASSERT_TRUE(std::ranges::equal(x.counts(a), y.counts(a)))
                << "particle " << i << ", action " << a << ", update " << updates;
          }
        }
        const int a = h.action(t);
        const std::size_t da = distinct_blocks(with_memo.particles(), a);
        const std::size_t db = distinct_blocks(plain.particles(), a);
        EXPECT_LE(da, db);
        if (da < db) ++fewer;
        if (da < with_memo.size()) ++shared_steps;
      }
    }
  }
  // The memo did something: copies that made the same step kept one block, so most updates
  // end with fewer distinct blocks than the plain filter holds.
  EXPECT_GT(fewer, updates / 2);
  EXPECT_GT(shared_steps, 0u);
}

INSTANTIATE_TEST_SUITE_P(SerialAndBlocks, FilterMemo, ::testing::Values(0u, 16u));

// ---- Allocation-free steady state ------------------------------------------------------

TEST(BayesAdaptiveFilterAllocations, UpdateAllocatesNothingOnceWarm) {
  const auto model = tiny_model();
  bn::Rng rng(fbrl::testing::seed(23));
  BayesAdaptiveFilter filter{BayesAdaptivePropagator(model)};
  filter.assign(model->sample_prior_particles(200, PriorGraphs::sample, rng));
  const History h = tiny_history();
  const auto step = [&](std::int64_t t) { (void)filter.update(h.action(t), h.percept(t), rng); };
  for (int warm = 0; warm < 200; ++warm) step(warm % 2 == 0 ? 0 : 3);
  const auto before = fbrl::testing::allocation_count();
  for (int k = 0; k < 50; ++k) step(k % 2 == 0 ? 0 : 3);
  EXPECT_EQ(fbrl::testing::allocation_count() - before, 0u);
}

}  // namespace
}  // namespace fbrl::inference
