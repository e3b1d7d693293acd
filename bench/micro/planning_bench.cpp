// Micro-benchmarks of the planning module. Run:
//   build/bench/micro/fbrl_planning_bench --benchmark_min_time=1
//
//   PomcpTiger/<sims>          plain POMCP on the continuing example Tiger (known model,
//                              gamma 0.95, c = 110, depth 90): one search of <sims> simulations
//                              from the uniform belief per iteration. Counter: sims_per_s.
//   PomcpTigerFullStep/<sims>  the same with rollouts through step() (observations sampled and
//                              thrown away) instead of the model's rollout_step hook.
//   BaPomcpTiger/<sims>        BA-POMCP on the same Tiger as a tabular BA-POMDP (prior counts
//                              10 * true probabilities, 100 particles sharing them), counts
//                              incremented in place and undone; same options.
//   BaStep                     one BA-POMCP-step (sample s', o from the counts, increment in
//                              place, log the undo) on Tiger, undone every 90 steps.
//   BaPropagate490             one real belief-update step (propagate) of a particle of a
//                              490-state, 4-action, 490-observation model, including the
//                              copy-on-write clone of the two rows it writes.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "fbrl/bn/random.hpp"
#include "fbrl/planning/ba_pomcp.hpp"
#include "fbrl/planning/pomcp.hpp"
#include "fbrl/planning/tabular_counts.hpp"
#include "fbrl/planning/tiger_example.hpp"

namespace {

using fbrl::planning::BaParticle;
using fbrl::planning::BaParticleSampler;
using fbrl::planning::BaPomdp;
using fbrl::planning::Pomcp;
using fbrl::planning::PomcpOptions;
using fbrl::planning::StepResult;
using fbrl::planning::TabularCounts;
using fbrl::planning::examples::Tiger;
using fbrl::planning::examples::TigerBelief;

PomcpOptions tiger_options(std::int64_t sims) {
  PomcpOptions options;
  options.exploration = 110.0;
  options.max_depth = 90;
  options.simulations = sims;
  return options;
}

template <class Model, class Belief>
void run_searches(benchmark::State& state, const Model& model, Belief& belief) {
  Pomcp planner(model, tiger_options(state.range(0)));
  fbrl::bn::Rng rng(20190513);
  std::int64_t sims = 0;
  for (auto _ : state) {
    planner.clear();
    const auto r = planner.search(belief, rng);
    benchmark::DoNotOptimize(r.action);
    sims += r.simulations;
  }
  state.counters["sims_per_s"] =
      benchmark::Counter(static_cast<double>(sims), benchmark::Counter::kIsRate);
  state.counters["nodes"] = static_cast<double>(planner.num_nodes());
}

void PomcpTiger(benchmark::State& state) {
  const Tiger tiger(0.95, /*continuing=*/true);
  TigerBelief belief{0.5};
  run_searches(state, tiger, belief);
}
BENCHMARK(PomcpTiger)->Arg(1000)->Arg(100000)->Unit(benchmark::kMillisecond);

// Tiger without the rollout_step hook.
struct TigerFullStep {
  using State = int;
  using Action = int;
  using Observation = int;
  Tiger tiger{0.95, true};
  [[nodiscard]] int num_actions() const { return 3; }
  [[nodiscard]] double discount() const { return 0.95; }
  StepResult<int> step(int& s, int a, fbrl::bn::Rng& rng) const { return tiger.step(s, a, rng); }
};

void PomcpTigerFullStep(benchmark::State& state) {
  const TigerFullStep tiger;
  TigerBelief belief{0.5};
  run_searches(state, tiger, belief);
}
BENCHMARK(PomcpTigerFullStep)->Arg(100000)->Unit(benchmark::kMillisecond);

struct TigerKnown {
  [[nodiscard]] double reward(int s, int a, int) const noexcept { return Tiger::reward(s, a); }
  [[nodiscard]] bool terminal(int, int, int) const noexcept { return false; }
};

TabularCounts tiger_counts(double total) {
  const Tiger tiger;
  TabularCounts c(2, 3, 2);
  for (int s = 0; s < 2; ++s) {
    for (int a = 0; a < 3; ++a) {
      const double row[] = {total * Tiger::transition(s, a, 0), total * Tiger::transition(s, a, 1)};
      c.set_transition_row(s, a, row);
    }
  }
  for (int a = 0; a < 3; ++a) {
    for (int s = 0; s < 2; ++s) {
      const double row[] = {total * tiger.observation(a, s, 0), total * tiger.observation(a, s, 1)};
      c.set_observation_row(a, s, row);
    }
  }
  return c;
}

void BaPomcpTiger(benchmark::State& state) {
  const BaPomdp<TigerKnown> model(2, 3, 2, 0.95, TigerKnown{});
  const TabularCounts prior = tiger_counts(10.0);
  std::vector<BaParticle> particles;
  for (int i = 0; i < 100; ++i) particles.push_back({i % 2, prior});
  BaParticleSampler belief(particles);
  run_searches(state, model, belief);
}
BENCHMARK(BaPomcpTiger)->Arg(1000)->Arg(100000)->Unit(benchmark::kMillisecond);

void BaStep(benchmark::State& state) {
  const BaPomdp<TigerKnown> model(2, 3, 2, 0.95, TigerKnown{});
  BaParticle particle{0, tiger_counts(10.0)};
  BaPomdp<TigerKnown>::State st;
  st.counts = &particle.counts;
  fbrl::bn::Rng rng(7);
  int depth = 0;
  for (auto _ : state) {
    const auto r = model.step(st, static_cast<int>(rng.below(3)), rng);
    benchmark::DoNotOptimize(r.observation);
    if (++depth == 90) {
      model.end_simulation(st);
      depth = 0;
    }
  }
  model.end_simulation(st);
}
BENCHMARK(BaStep);

void BaPropagate490(benchmark::State& state) {
  constexpr int kS = 490;
  constexpr int kA = 4;
  struct NoReward {
    [[nodiscard]] double reward(int, int, int) const { return 0.0; }
    [[nodiscard]] bool terminal(int, int, int) const { return false; }
  };
  const BaPomdp<NoReward> model(kS, kA, kS, 0.95, NoReward{});
  TabularCounts prior(kS, kA, kS);
  std::vector<double> row(kS, 0.0);
  for (int s = 0; s < kS; ++s) {
    for (int a = 0; a < kA; ++a) {
      std::fill(row.begin(), row.end(), 0.0);
      row[static_cast<std::size_t>((s + 10 * (a + 1)) % kS)] = 9.5;
      row[static_cast<std::size_t>(s)] = 0.5;
      prior.set_transition_row(s, a, row);
      std::fill(row.begin(), row.end(), 0.0);
      row[static_cast<std::size_t>(s)] = 8.0;
      row[static_cast<std::size_t>((s + 1) % kS)] = 2.0;
      prior.set_observation_row(a, s, row);
    }
  }
  fbrl::bn::Rng rng(11);
  BaParticle shared{0, prior};
  for (auto _ : state) {
    BaParticle p = shared;  // shares every row: the update clones two
    const double w = model.propagate(p, static_cast<int>(rng.below(kA)), p.state, rng);
    benchmark::DoNotOptimize(w);
  }
}
BENCHMARK(BaPropagate490);

}  // namespace
