// Micro-benchmarks of the bn hot paths.
//   BM_BDFamilyScoreHeldCounts   BD family score from counts already held (8 configs x 2 values)
//   BM_FreshLocalScore           a local score counted afresh from 1000 rows (37 columns)
//   BM_BDScoreAlarmSized         a whole structure's BD score on 1000 x 37 rows (fresh scorer)
//   BM_SampleDbnStep             sampling all output nodes of a DBN step (per node: items/s)
//   BM_HillClimbAlarmSized       a whole hill-climbing search, 37 variables, 1000 rows
//   BM_OrderMcmcPrecompute       order MCMC's family tables, 37 variables, in-degree 3
//   BM_OrderMcmcStep             one order-MCMC swap step after precomputation
//   BM_Recovery/rows             not a speed figure: SHD of hill climbing against the truth
#include <benchmark/benchmark.h>

#include <algorithm>
#include <vector>

#include "fbrl/bn/bn.hpp"

namespace {

using namespace fbrl::bn;

static void BM_RngUniform(benchmark::State& state) {
  Rng rng(1);
  for (auto _ : state) benchmark::DoNotOptimize(rng.uniform());
}
BENCHMARK(BM_RngUniform);

CountTable held_counts() {
  Rng rng(2);
  CountTable counts(8, 2);
  for (int i = 0; i < 1000; ++i) {
    counts.add(static_cast<int>(rng.below(8)), static_cast<int>(rng.below(2)));
  }
  return counts;
}

// BDeu(1) on a family with 8 parent configurations and 2 values, counts from 1000 rows.
static void BM_BDFamilyScoreHeldCounts(benchmark::State& state) {
  const CountTable counts = held_counts();
  const UniformBDTable table(1.0 / 16.0, 2, 1000);
  for (auto _ : state) {
    benchmark::DoNotOptimize(&counts);
    benchmark::DoNotOptimize(table.score(counts));
  }
}
BENCHMARK(BM_BDFamilyScoreHeldCounts);

// The same family through the general formula (one log-gamma per term), for reference.
static void BM_BDFamilyScoreGeneralFormula(benchmark::State& state) {
  const CountTable counts = held_counts();
  const CountTable prior(8, 2, 1.0 / 16.0);
  for (auto _ : state) {
    benchmark::DoNotOptimize(&counts);
    benchmark::DoNotOptimize(bd_family_score(prior, counts));
  }
}
BENCHMARK(BM_BDFamilyScoreGeneralFormula);

Dataset alarm_like_data(int rows) {
  Rng rng(3);
  std::vector<int> cards(37);
  for (auto& c : cards) c = 2 + static_cast<int>(rng.below(3));
  Dataset d(FactoredSpace::from_cardinalities(cards));
  std::vector<int> row(cards.size());
  for (int r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < cards.size(); ++c) {
      row[c] = static_cast<int>(rng.below(static_cast<std::uint64_t>(cards[c])));
    }
    d.add_row(row);
  }
  return d;
}

// Counting 1000 rows for (node, parents) and scoring, no cache; state.range(0) parents.
static void BM_FreshLocalScore(benchmark::State& state) {
  const Dataset data = alarm_like_data(1000);
  BDScore score(data, PriorCounts::bdeu(1.0));
  const int num_parents = static_cast<int>(state.range(0));
  std::vector<std::vector<int>> families;
  for (int node = 0; node < 30; ++node) {
    std::vector<int> ps;
    for (int k = 1; k <= num_parents; ++k) ps.push_back(node + k);
    families.push_back(ps);
  }
  for (int node = 0; node < 30; ++node) (void)score.compute_family(node, families[node]);  // warm
  int node = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(score.compute_family(node, families[node]));
    node = node == 29 ? 0 : node + 1;
  }
}
BENCHMARK(BM_FreshLocalScore)->Arg(0)->Arg(1)->Arg(2)->Arg(3);

// A whole BD score as one call of fbrl.bn.bd_score does it: a fresh BDScore on 1000 x 37 rows
// (alarm-sized) and the families of a structure where node i has parents i+1..i+3.
// bench/python/bd_score_overhead.py times the Python call on the same data and structure.
static void BM_BDScoreAlarmSized(benchmark::State& state) {
  const Dataset data = alarm_like_data(1000);
  const auto cards = data.space.cardinalities();
  TwoSliceStructure s({}, std::vector<int>(cards.begin(), cards.end()));
  for (int i = 0; i < 37; ++i) {
    std::vector<int> ps;
    for (int k = 1; k <= 3 && i + k < 37; ++k) ps.push_back(i + k);
    s.set_parents(i, ps);
  }
  double total = 0.0;
  for (auto _ : state) {
    BDScore score(data, PriorCounts::bdeu(1.0));
    const auto families = score.families(s);
    total = 0.0;
    for (double f : families) total += f;
    benchmark::DoNotOptimize(total);
  }
  state.counters["total"] = total;
}
BENCHMARK(BM_BDScoreAlarmSized);

// A DBN step: 8 binary inputs, 8 binary outputs each with 3 parents (2 inputs, 1 output).
static void BM_SampleDbnStep(benchmark::State& state) {
  const int n = 8;
  TwoSliceStructure s(std::vector<int>(n, 2), std::vector<int>(n, 2));
  for (int j = 0; j < n; ++j) {
    std::vector<int> ps{j, (j + 1) % n};
    if (j > 0) ps.push_back(n + j - 1);
    s.set_parents(j, ps);
  }
  Network net(s, 1.0);
  Rng rng(4);
  CountTable draw;
  for (int j = 0; j < n; ++j) {
    Network ones(s, 1.0);
    ones.table(j).sample_dirichlet(rng, draw);
    net.table(j) = draw;
  }
  std::vector<int> values(2 * n, 0);
  for (auto _ : state) {
    net.sample_outputs(values, rng);
    benchmark::DoNotOptimize(values.data());
    values[0] = values[n];  // feed back so inputs vary
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_SampleDbnStep);

// One output node with 3 binary input parents: the cost of sampling a single node.
static void BM_SampleOneOutputNode(benchmark::State& state) {
  TwoSliceStructure s(std::vector<int>(3, 2), std::vector<int>(1, 2));
  s.set_parents(0, {0, 1, 2});
  Network ones(s, 1.0);
  Network net(s);
  Rng rng(6);
  ones.table(0).sample_dirichlet(rng, net.table(0));
  std::vector<int> values{0, 1, 1, 0};
  for (auto _ : state) {
    net.sample_outputs(values, rng);
    benchmark::DoNotOptimize(values.data());
    values[0] = values[3];
  }
}
BENCHMARK(BM_SampleOneOutputNode);

// Probability of a full output assignment of the same DBN step.
static void BM_DbnStepProbability(benchmark::State& state) {
  const int n = 8;
  TwoSliceStructure s(std::vector<int>(n, 2), std::vector<int>(n, 2));
  for (int j = 0; j < n; ++j) s.set_parents(j, {j, (j + 1) % n});
  Network net(s, 1.0);
  std::vector<int> values(2 * n, 1);
  for (auto _ : state) {
    benchmark::DoNotOptimize(values.data());
    benchmark::DoNotOptimize(net.log_probability(values));
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_DbnStepProbability);

// One structure-MCMC iteration on the 37-column data (cached families after warm-up).
static void BM_StructureMcmcStep(benchmark::State& state) {
  const Dataset data = alarm_like_data(1000);
  BDScore score(data, PriorCounts::bdeu(1.0));
  StructurePrior prior(0, 37);
  prior.set_max_in_degree(3);
  TwoSliceStructure s(
      {}, std::vector<int>(data.space.cardinalities().begin(), data.space.cardinalities().end()));
  double lp = score.total(s) + prior.log_prior(s);
  Rng rng(5);
  for (auto _ : state) {
    benchmark::DoNotOptimize(structure_mcmc_step(s, lp, score, prior, 0.1, rng));
  }
}
BENCHMARK(BM_StructureMcmcStep);

// A random network of alarm's size: 37 nodes of 2-4 states; node j takes min(j, U{0..3})
// distinct parents among the earlier nodes (about 50 edges), CPTs drawn from Dirichlet(0.5).
Network alarm_sized_network(std::uint64_t seed) {
  Rng rng(seed);
  std::vector<int> cards(37);
  for (auto& c : cards) c = 2 + static_cast<int>(rng.below(3));
  TwoSliceStructure s({}, cards);
  for (int j = 1; j < 37; ++j) {
    const int k = std::min<int>(j, static_cast<int>(rng.below(4)));
    std::vector<int> ps;
    while (static_cast<int>(ps.size()) < k) {
      const int p = static_cast<int>(rng.below(static_cast<std::uint64_t>(j)));
      if (std::find(ps.begin(), ps.end(), p) == ps.end()) ps.push_back(p);
    }
    s.set_parents(j, ps);
  }
  Network prior(s, 0.5);
  Network net(s);
  for (int j = 0; j < 37; ++j) prior.table(j).sample_dirichlet(rng, net.table(j));
  return net;
}

Dataset sample_network(const Network& net, int rows, std::uint64_t seed) {
  Rng rng(seed);
  const auto cards = net.structure().cardinalities();
  Dataset d(FactoredSpace::from_cardinalities(std::vector<int>(cards.begin(), cards.end())));
  std::vector<int> v(cards.size());
  for (int r = 0; r < rows; ++r) {
    net.sample_outputs(v, rng);
    d.add_row(v);
  }
  return d;
}

// The whole search from the empty graph, no restarts, no family score cached: every local score
// it needs is counted from the 1000 rows inside the timed region. Arg 0: a fresh BDScore per
// search, so the log-gamma tables of BDeu (one per distinct prior count and cardinality) are built
// inside the timed region too. Arg 1: the tables kept from a previous search (clear_cache), i.e.
// the search itself.
static void BM_HillClimbAlarmSized(benchmark::State& state) {
  const Network truth = alarm_sized_network(11);
  const Dataset data = sample_network(truth, 1000, 12);
  const StructurePrior prior(0, 37);
  const bool warm_tables = state.range(0) != 0;
  Rng rng(13);
  BDScore kept(data, PriorCounts::bdeu(1.0));
  (void)hill_climb(kept, prior, {}, rng);
  double families = 0.0, moves = 0.0;
  for (auto _ : state) {
    if (warm_tables) {
      kept.clear_cache();
      const SearchResult r = hill_climb(kept, prior, {}, rng);
      benchmark::DoNotOptimize(r.objective);
      families = static_cast<double>(kept.cache_size());
      moves = static_cast<double>(r.moves);
    } else {
      BDScore score(data, PriorCounts::bdeu(1.0));
      const SearchResult r = hill_climb(score, prior, {}, rng);
      benchmark::DoNotOptimize(r.objective);
      families = static_cast<double>(score.cache_size());
      moves = static_cast<double>(r.moves);
    }
  }
  state.counters["families_scored"] = families;
  state.counters["moves"] = moves;
}
BENCHMARK(BM_HillClimbAlarmSized)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

static void BM_OrderMcmcPrecompute(benchmark::State& state) {
  const Network truth = alarm_sized_network(11);
  const Dataset data = sample_network(truth, 1000, 12);
  const StructurePrior prior(0, 37);
  BDScore score(data, PriorCounts::bdeu(1.0));
  double sets = 0.0;
  for (auto _ : state) {
    const OrderScores scores(score, prior, 3);
    sets = static_cast<double>(scores.sets_per_output()) * 37.0;
  }
  state.counters["family_scores"] = sets;
}
BENCHMARK(BM_OrderMcmcPrecompute)->Unit(benchmark::kMillisecond);

static void BM_OrderMcmcStep(benchmark::State& state) {
  const Network truth = alarm_sized_network(11);
  const Dataset data = sample_network(truth, 1000, 12);
  const StructurePrior prior(0, 37);
  BDScore score(data, PriorCounts::bdeu(1.0));
  const OrderScores scores(score, prior, 3);
  std::vector<int> order(37);
  for (int i = 0; i < 37; ++i) order[i] = i;
  OrderSampler sampler(scores, order);
  Rng rng(14);
  for (int i = 0; i < 2000; ++i) (void)sampler.step(rng);  // leave the starting order
  std::int64_t accepted = 0;
  for (auto _ : state) accepted += sampler.step(rng) ? 1 : 0;
  state.counters["acceptance"] = static_cast<double>(accepted) /
                                 static_cast<double>(std::max<std::int64_t>(1, state.iterations()));
}
BENCHMARK(BM_OrderMcmcStep)->Unit(benchmark::kMicrosecond);

// Structure recovery on the alarm-sized network: hill climbing (BDeu(1), 10 restarts of 5 moves)
// on state.range(0) rows. Counters: SHD against the true DAG, its parts, and the CPDAG distance
// (the fair one for a score-equivalent score). One run per size; the time is incidental.
static void BM_Recovery(benchmark::State& state) {
  const Network truth = alarm_sized_network(11);
  const Dataset data = sample_network(truth, static_cast<int>(state.range(0)), 15);
  const StructurePrior prior(0, 37);
  StructureDifference d;
  int cpdag_shd = 0;
  for (auto _ : state) {
    BDScore score(data, PriorCounts::bdeu(1.0));
    Rng rng(16);
    HillClimbOptions options;
    options.restarts = 10;
    options.perturbation = 5;
    const SearchResult r = hill_climb(score, prior, options, rng);
    d = compare_structures(truth.structure(), r.structure);
    cpdag_shd = cpdag_hamming_distance(truth.structure(), r.structure);
  }
  state.counters["true_edges"] = truth.structure().num_edges();
  state.counters["shd"] = d.shd();
  state.counters["extra"] = d.extra;
  state.counters["missing"] = d.missing;
  state.counters["reversed"] = d.reversed;
  state.counters["cpdag_shd"] = cpdag_shd;
}
BENCHMARK(BM_Recovery)
    ->Arg(100)
    ->Arg(300)
    ->Arg(1000)
    ->Arg(3000)
    ->Arg(10000)
    ->Arg(30000)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

}  // namespace
