// The score cache, hill climbing and tabu search: cache deltas against a full rescore along a long
// random walk, local optimality checked move by move, global optima against every DAG on five
// nodes, constraints (max parents, required and forbidden edges), and structure comparison.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "fbrl/bn/bn.hpp"
#include "fbrl_test.hpp"
#include "learn_test_support.hpp"

namespace fbrl::bn {
namespace {

using testing::fresh_objective;
using testing::random_network;
using testing::sample_rows;

// Every edit of `s`, applicable or not.
std::vector<EdgeEdit> all_edits(const TwoSliceStructure& s) {
  std::vector<EdgeEdit> out;
  for (int c = 0; c < s.num_outputs(); ++c) {
    for (int p = 0; p < s.num_nodes(); ++p) {
      if (p == s.output_node(c)) continue;
      for (EditKind k : {EditKind::kAdd, EditKind::kRemove, EditKind::kReverse}) {
        out.push_back({k, p, c});
      }
    }
  }
  return out;
}

// Is `e` applicable and the result admitted by the prior? (Independent of ScoreCache.)
bool admitted_after(const TwoSliceStructure& s, const StructurePrior& prior, const EdgeEdit& e) {
  if (!is_applicable(s, e)) return false;
  TwoSliceStructure t = s;
  apply_edit(t, e);
  return prior.admits(t);
}

TEST(ScoreCache, DeltasEqualFullRescoreAlongRandomWalk) {
  Rng rng(fbrl::testing::seed(161));
  // Two inputs and six outputs of 2-3 states, an in-degree bound, a required and a forbidden
  // edge and a non-uniform edge probability, so every branch of the prior is exercised.
  const Network truth = random_network({2, 3}, {2, 3, 2, 2, 3, 2}, 0.5, 3, 0.5, rng);
  const Dataset data = sample_rows(truth, 300, rng);
  BDScore score(data, PriorCounts::bdeu(2.0), 2);
  BDScore fresh(data, PriorCounts::bdeu(2.0), 2);
  StructurePrior prior(2, 6, 0.5);
  prior.set_max_in_degree(3);
  prior.set_max_in_degree(4, 1);  // output 4 alone has a tighter bound
  prior.require_edge(0, 1);
  prior.forbid_edge(4, 3);  // node 4 (output 2) -> output 3
  prior.forbid_edge(5, 0);
  prior.set_edge_probability(1, 3, 0.2);
  TwoSliceStructure start({2, 3}, {2, 3, 2, 2, 3, 2});
  prior.add_required_edges(start);
  ScoreCache cache(score, prior, start);
  int checked = 0;
  for (int step = 0; step < 400; ++step) {
    const TwoSliceStructure& s = cache.structure();
    const double before = fresh_objective(fresh, prior, s);
    ASSERT_NEAR(cache.objective(), before, 1e-8 * (1.0 + std::abs(before)));
    // Legality: allowed() agrees with applying the edit and asking the prior, for every edit.
    for (const EdgeEdit& e : all_edits(s)) {
      ASSERT_EQ(cache.allowed(e), admitted_after(s, prior, e)) << to_string(s, e);
    }
    // Every move the cache lists is allowed and its delta is the full rescore's difference.
    std::vector<EdgeEdit> moves;
    cache.for_each_move([&](const EdgeEdit& e, double d) {
      ASSERT_TRUE(cache.allowed(e));
      TwoSliceStructure t = s;
      apply_edit(t, e);
      const double after = fresh_objective(fresh, prior, t);
      ASSERT_NEAR(d, after - before, 1e-8 * (1.0 + std::abs(before))) << to_string(s, e);
      ASSERT_EQ(cache.delta(e), d);
      moves.push_back(e);
      ++checked;
    });
    int allowed = 0;
    for (const EdgeEdit& e : all_edits(s)) allowed += cache.allowed(e) ? 1 : 0;
    ASSERT_EQ(static_cast<int>(moves.size()), allowed);  // BDeu: no move has objective -inf
    ASSERT_FALSE(moves.empty());
    // Take a random move; only the changed columns are recomputed.
    const EdgeEdit e = moves[static_cast<std::size_t>(rng.below(moves.size()))];
    const auto columns = cache.columns_recomputed();
    cache.apply(e);
    EXPECT_EQ(cache.columns_recomputed() - columns, e.kind == EditKind::kReverse ? 2 : 1);
  }
  EXPECT_GT(checked, 400 * 20);
}

TEST(ScoreCache, RejectsStartOutsidePriorAndDisallowedEdits) {
  Rng rng(fbrl::testing::seed(162));
  const Network truth = random_network({}, {2, 2, 2}, 0.7, 2, 1.0, rng);
  const Dataset data = sample_rows(truth, 50, rng);
  BDScore score(data, PriorCounts::k2());
  StructurePrior prior(0, 3);
  prior.forbid_edge(0, 1);
  TwoSliceStructure s({}, {2, 2, 2});
  s.set_parents(1, {0});
  EXPECT_THROW(ScoreCache(score, prior, s), InvalidArgument);
  ScoreCache cache(score, prior, TwoSliceStructure({}, {2, 2, 2}));
  EXPECT_THROW(cache.apply({EditKind::kAdd, 0, 1}), InvalidArgument);
  EXPECT_THROW(cache.apply({EditKind::kRemove, 1, 2}), InvalidArgument);
}

// No allowed edit improves the objective by more than `tol` (checked by full rescoring).
void expect_local_optimum(BDScore& fresh, const StructurePrior& prior, const TwoSliceStructure& s,
                          double tol) {
  const double here = fresh_objective(fresh, prior, s);
  for (const EdgeEdit& e : all_edits(s)) {
    if (!admitted_after(s, prior, e)) continue;
    TwoSliceStructure t = s;
    apply_edit(t, e);
    EXPECT_LE(fresh_objective(fresh, prior, t), here + tol) << to_string(s, e);
  }
}

TEST(HillClimb, EndsAtALocalOptimumThatRespectsTheConstraints) {
  Rng rng(fbrl::testing::seed(163));
  const Network truth = random_network({}, {2, 3, 2, 4, 2, 3, 2, 2, 3}, 0.4, 3, 0.5, rng);
  const Dataset data = sample_rows(truth, 400, rng);
  BDScore score(data, PriorCounts::bdeu(1.0));
  BDScore fresh(data, PriorCounts::bdeu(1.0));
  StructurePrior prior(0, 9);
  prior.set_max_in_degree(2);
  prior.require_edge(8, 0);  // whitelist: node 8 -> node 0
  prior.forbid_edge(0, 1);   // blacklist
  prior.forbid_edge(1, 0);
  HillClimbOptions options;
  const SearchResult r = hill_climb(score, prior, options, rng);
  EXPECT_TRUE(prior.admits(r.structure));
  EXPECT_TRUE(r.structure.has_edge(8, 0));
  for (int c = 0; c < 9; ++c) EXPECT_LE(r.structure.parents(c).size(), 2u);
  EXPECT_NEAR(r.objective, fresh_objective(fresh, prior, r.structure), 1e-8);
  EXPECT_NEAR(r.score, score.total(r.structure), 1e-8);
  EXPECT_GT(r.moves, 3);
  expect_local_optimum(fresh, prior, r.structure, options.min_improvement);
  // Restarts never return something worse, and their result is a local optimum too.
  options.restarts = 5;
  options.perturbation = 3;
  const SearchResult rr = hill_climb(score, prior, options, rng);
  EXPECT_GE(rr.objective, r.objective - 1e-9);
  EXPECT_EQ(rr.climbs, 6);
  expect_local_optimum(fresh, prior, rr.structure, options.min_improvement);
  // A start graph is honoured: climbing from the local optimum makes no move.
  options.restarts = 0;
  options.start = r.structure;
  const SearchResult again = hill_climb(score, prior, options, rng);
  EXPECT_EQ(again.moves, 0);
  EXPECT_EQ(again.structure, r.structure);
}

TEST(HillClimb, BadStartsAndOptionsAreTypedErrors) {
  Rng rng(fbrl::testing::seed(164));
  const Network truth = random_network({}, {2, 2, 2}, 0.7, 2, 1.0, rng);
  const Dataset data = sample_rows(truth, 50, rng);
  BDScore score(data, PriorCounts::k2());
  StructurePrior prior(0, 3);
  prior.require_edge(0, 1);
  prior.require_edge(1, 0);  // a required cycle
  EXPECT_THROW((void)hill_climb(score, prior, {}, rng), InvalidArgument);
  StructurePrior ok(0, 3);
  HillClimbOptions bad;
  bad.restarts = 2;
  bad.perturbation = 0;
  EXPECT_THROW((void)hill_climb(score, ok, bad, rng), InvalidArgument);
  TabuOptions tabu;
  tabu.tabu_length = 0;
  EXPECT_THROW((void)tabu_search(score, ok, tabu), InvalidArgument);
  ok.set_max_in_degree(0);
  HillClimbOptions start;
  start.start = TwoSliceStructure({}, {2, 2, 2});
  start.start->set_parents(2, {0});
  EXPECT_THROW((void)hill_climb(score, ok, start, rng), InvalidArgument);
}

// Five static nodes, every one of the 29281 DAGs scored: hill climbing with 50 restarts, each
// perturbing the best graph by 10 random moves, reaches the global optimum on each of six random
// problems (fixed seeds). Hill climbing guarantees nothing: with other root seeds
// (FBRL_TEST_SEED=1..10) one set of six problems in ten has a problem that needs more restarts.
// Tabu search, which always starts like plain hill climbing, never ends below it.
TEST(HillClimb, RestartsFindTheGlobalOptimumOnFiveNodes) {
  const std::vector<int> cards{2, 3, 2, 2, 3};
  int plain_misses = 0;
  for (int problem = 0; problem < 6; ++problem) {
    Rng rng(fbrl::testing::seed(170 + problem));
    const Network truth = random_network({}, cards, 0.5, 3, 0.4, rng);
    const Dataset data = sample_rows(truth, 60, rng);
    BDScore score(data, PriorCounts::bdeu(1.0));
    StructurePrior prior(0, 5);
    double best = -HUGE_VAL;
    const auto count = testing::for_each_dag(
        score, prior, 5, [&](const std::vector<unsigned>&, double v) { best = std::max(best, v); });
    ASSERT_EQ(count, 29281);
    HillClimbOptions options;
    const SearchResult plain = hill_climb(score, prior, options, rng);
    if (plain.objective < best - 1e-9) ++plain_misses;
    options.restarts = 50;
    options.perturbation = 10;
    const SearchResult restarted = hill_climb(score, prior, options, rng);
    EXPECT_NEAR(restarted.objective, best, 1e-9) << "problem " << problem;
    const SearchResult tabu = tabu_search(score, prior, {});
    EXPECT_GE(tabu.objective, plain.objective - 1e-9) << "problem " << problem;
    EXPECT_LE(tabu.objective, best + 1e-9);
  }
  // Not asserted (it depends on the problems), but reported: how often one climb is not enough.
  RecordProperty("plain_hill_climbing_misses", plain_misses);
}

TEST(TabuSearch, EscapesLocalOptimaAndRespectsConstraints) {
  Rng rng(fbrl::testing::seed(165));
  const Network truth = random_network({}, {2, 3, 2, 4, 2, 3, 2, 2}, 0.4, 3, 0.5, rng);
  const Dataset data = sample_rows(truth, 300, rng);
  BDScore score(data, PriorCounts::bdeu(1.0));
  BDScore fresh(data, PriorCounts::bdeu(1.0));
  StructurePrior prior(0, 8);
  prior.set_max_in_degree(2);
  prior.forbid_edge(3, 1);
  TabuOptions options;
  options.tabu_length = 15;
  options.patience = 15;
  const SearchResult t = tabu_search(score, prior, options);
  const SearchResult h = hill_climb(score, prior, {}, rng);
  EXPECT_TRUE(prior.admits(t.structure));
  EXPECT_GE(t.objective, h.objective - 1e-9);
  EXPECT_GE(t.moves, h.moves + 1);  // it went on past the hill-climbing optimum
  EXPECT_NEAR(t.objective, fresh_objective(fresh, prior, t.structure), 1e-8);
}

TEST(Compare, HammingDistancesAndEquivalence) {
  const std::vector<int> cards{2, 2, 2, 2};
  auto dag = [&](std::vector<std::vector<int>> ps) {
    TwoSliceStructure s({}, cards);
    for (int c = 0; c < 4; ++c) s.set_parents(c, ps[c]);
    return s;
  };
  const auto chain = dag({{}, {0}, {1}, {}});       // 0 -> 1 -> 2
  const auto back = dag({{1}, {2}, {}, {}});        // 0 <- 1 <- 2
  const auto collider = dag({{}, {0, 2}, {}, {}});  // 0 -> 1 <- 2
  const auto extra = dag({{}, {0}, {1}, {2}});      // chain plus 2 -> 3
  EXPECT_EQ(structural_hamming_distance(chain, chain), 0);
  const auto d = compare_structures(chain, back);
  EXPECT_EQ(d.reversed, 2);
  EXPECT_EQ(d.shd(), 2);
  const auto e = compare_structures(chain, extra);
  EXPECT_EQ(e.extra, 1);
  EXPECT_EQ(e.missing, 0);
  EXPECT_EQ(compare_structures(extra, chain).missing, 1);
  EXPECT_TRUE(markov_equivalent(chain, back));
  EXPECT_FALSE(markov_equivalent(chain, collider));
  EXPECT_EQ(cpdag_hamming_distance(chain, back), 0);
  EXPECT_EQ(cpdag_hamming_distance(chain, collider), 2);  // both edges become directed
  // The collider's CPDAG keeps its edges directed; a chain's are undirected.
  const Cpdag c = cpdag(collider);
  EXPECT_TRUE(c.directed(0, 1));
  EXPECT_TRUE(c.directed(2, 1));
  EXPECT_TRUE(cpdag(chain).undirected(0, 1));
  // Meek rule 1: 0 -> 1 <- 2 and 1 -> 3 makes 1 -> 3 compelled.
  const auto r1 = dag({{}, {0, 2}, {}, {1}});
  EXPECT_TRUE(cpdag(r1).directed(1, 3));
  EXPECT_THROW((void)structural_hamming_distance(chain, TwoSliceStructure({}, {2, 2})),
               InvalidArgument);
}

TEST(Compare, EquivalentDagsHaveEqualBDeuScores) {
  // The CPDAG test matches the score: every DAG on 4 nodes Markov equivalent to a random DAG has
  // its BDeu score (score equivalence).
  Rng rng(fbrl::testing::seed(166));
  const std::vector<int> cards{2, 3, 2, 2};
  const Network truth = random_network({}, cards, 0.6, 3, 0.5, rng);
  const Dataset data = sample_rows(truth, 80, rng);
  BDScore score(data, PriorCounts::bdeu(1.0));
  StructurePrior prior(0, 4);
  const TwoSliceStructure& g = truth.structure();
  const double target = score.total(g) + prior.log_prior(g);
  int equivalent = 0;
  (void)testing::for_each_dag(score, prior, 4, [&](const std::vector<unsigned>& m, double v) {
    const TwoSliceStructure s = testing::from_masks(cards, m);
    if (markov_equivalent(s, g)) {
      ++equivalent;
      EXPECT_NEAR(v, target, 1e-9);
    }
  });
  EXPECT_GE(equivalent, 1);
  EXPECT_LT(equivalent, 543);
}

TEST(FitNetwork, PosteriorMeanTables) {
  // Columns (Y, X), X | Y. K2 (a = 1): Y=0 has X counts (1, 1) -> (2/4, 2/4); Y=1 has (0, 2) ->
  // (1/4, 3/4). Y alone: counts (2, 2) -> (3/6, 3/6).
  Dataset d(FactoredSpace::from_cardinalities(std::vector<int>{2, 2}));
  for (const auto& r : std::vector<std::vector<int>>{{0, 0}, {0, 1}, {1, 1}, {1, 1}}) d.add_row(r);
  TwoSliceStructure s({}, {2, 2});
  s.set_parents(1, {0});
  const Network net = fit_network(d, s, PriorCounts::k2());
  EXPECT_DOUBLE_EQ(net.table(1).count(0, 0), 0.5);
  EXPECT_DOUBLE_EQ(net.table(1).count(1, 0), 0.25);
  EXPECT_DOUBLE_EQ(net.table(1).count(1, 1), 0.75);
  EXPECT_DOUBLE_EQ(net.table(0).count(0, 1), 0.5);
  net.validate_probabilities();
}

}  // namespace
}  // namespace fbrl::bn
