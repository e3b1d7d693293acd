// Micro-benchmarks of the domains module. Run:
//   build/bench/micro/fbrl_domains_bench --benchmark_min_time=1
//
//   SimulatorStep/<preset>        one FactoredSimulator::step on the preset's true model
//                                 (sample s' and o through the DBN, encode o, reward, terminal),
//                                 random actions, restarting from the start state at episode end.
//   SimulatorRolloutStep/<preset> the same without the observation nodes (rollout_step).
//   FlatRewardTerminal/<preset>   reward + terminal on flat indices (decode twice each).
//   PriorCounts/<preset>          prior counts of the first learned node for its true parents
//                                 (what a structure search asks per family).
//   TabularPrior/<preset>         building the flat BA-POMCP prior.
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "fbrl/bn/random.hpp"
#include "fbrl/domains/presets.hpp"
#include "fbrl/domains/simulator.hpp"
#include "fbrl/domains/tabular.hpp"

namespace {

using namespace fbrl::domains;

const std::vector<std::string>& presets() {
  static const std::vector<std::string> names{"factored-tiger", "collision-avoidance", "gridworld",
                                              "gridworld-7"};
  return names;
}

template <bool kRollout>
void simulator_step(benchmark::State& state) {
  const FactoredDomain d = make_preset(presets()[static_cast<std::size_t>(state.range(0))]);
  const FactoredSimulator sim(d);
  fbrl::bn::Rng rng(42);
  FactoredSimulator::State s = sim.make_state();
  sim.sample_start(s, rng);
  const auto actions = static_cast<std::uint64_t>(d.num_actions);
  int steps = 0;
  for (auto _ : state) {
    const int a = static_cast<int>(rng.below(actions));
    bool terminal = false;
    if constexpr (kRollout) {
      const auto r = sim.rollout_step(s, a, rng);
      benchmark::DoNotOptimize(r.reward);
      terminal = r.terminal;
    } else {
      const auto r = sim.step(s, a, rng);
      benchmark::DoNotOptimize(r.observation);
      terminal = r.terminal;
    }
    if (terminal || ++steps == d.horizon) {
      sim.sample_start(s, rng);
      steps = 0;
    }
  }
  state.SetLabel(d.name);
  state.SetItemsProcessed(state.iterations());
}

void SimulatorStep(benchmark::State& state) { simulator_step<false>(state); }
void SimulatorRolloutStep(benchmark::State& state) { simulator_step<true>(state); }

void FlatRewardTerminalBench(benchmark::State& state) {
  const FactoredDomain d = make_preset(presets()[static_cast<std::size_t>(state.range(0))]);
  const FlatRewardTerminal flat(d);
  fbrl::bn::Rng rng(7);
  const auto size = static_cast<std::uint64_t>(d.state_space.size());
  for (auto _ : state) {
    const auto s = static_cast<std::int64_t>(rng.below(size));
    const auto sn = static_cast<std::int64_t>(rng.below(size));
    benchmark::DoNotOptimize(flat.reward(s, 0, sn));
    benchmark::DoNotOptimize(flat.terminal(s, 0, sn));
  }
  state.SetLabel(d.name);
}

void PriorCounts(benchmark::State& state) {
  const FactoredDomain d = make_preset(presets()[static_cast<std::size_t>(state.range(0))]);
  // The first learned node (every preset has one).
  int action = 0;
  int output = 0;
  [&] {
    for (int a = 0; a < d.num_actions; ++a) {
      for (int j = 0; j < static_cast<int>(d.learned[a].size()); ++j) {
        if (d.learned[a][j]) {
          action = a;
          output = j;
          return;
        }
      }
    }
  }();
  const auto parents = d.true_structure[action].parents(output);
  fbrl::bn::CountTable out = prior_table(d, action, output, parents);
  for (auto _ : state) {
    d.prior_counts(action, output, parents, out);
    benchmark::DoNotOptimize(out.data().data());
  }
  state.SetLabel(d.name);
}

void TabularPriorBench(benchmark::State& state) {
  const FactoredDomain d = make_preset(presets()[static_cast<std::size_t>(state.range(0))]);
  for (auto _ : state) {
    const TabularPrior p = make_tabular_prior(d);
    benchmark::DoNotOptimize(p.transitions.num_entries());
  }
  state.SetLabel(d.name);
}

BENCHMARK(SimulatorStep)->DenseRange(0, 3);
BENCHMARK(SimulatorRolloutStep)->DenseRange(0, 3);
BENCHMARK(FlatRewardTerminalBench)->Name("FlatRewardTerminal")->DenseRange(0, 3);
BENCHMARK(PriorCounts)->DenseRange(0, 3);
BENCHMARK(TabularPriorBench)->Name("TabularPrior")->DenseRange(0, 3)->Unit(benchmark::kMillisecond);

}  // namespace
