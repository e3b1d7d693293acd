// Micro-benchmarks of the bn hot paths.
//   BM_BDFamilyScoreHeldCounts   BD family score from counts already held (8 configs x 2 values)
//   BM_FreshLocalScore           a local score counted afresh from 1000 rows (37 columns)
//   BM_BDScoreAlarmSized         a whole structure's BD score on 1000 x 37 rows (fresh scorer)
//   BM_SampleDbnStep             sampling all output nodes of a DBN step (per node: items/s)
#include <benchmark/benchmark.h>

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

}  // namespace
