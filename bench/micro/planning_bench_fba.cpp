// Micro-benchmarks of FBA-POMCP and the agents on Factored Tiger (k = 7, |S| = 256). Run:
//   build/bench/micro/fbrl_planning_bench --benchmark_filter='Fba|FactoredTiger|AgentStep'
//
// Every search: gamma 0.95, c = 110, uniform random rollouts, one search of <sims> simulations
// per iteration from a belief of 100 particles, tree cleared in between. Counter: sims_per_s.
//
//   PomcpFactoredTiger/<variant>/<sims>   plain POMCP on the TRUE factored model (FactoredModel),
//                                         root states from a 100-particle state belief.
//   FbaPomcpFactoredTiger/<variant>/<mode>/<sims>
//                                         FBA-POMCP (FbaModel) on the same domain from 100 prior
//                                         particles (graphs drawn from the structure prior);
//                                         mode 0 incremental (FBA-POMCP-step, increments undone
//                                         at the end), 1 frozen counts, 2 root sampling.
//   variant 0: the paper's episodic Factored Tiger, depth 30 (a door ends a simulation);
//   variant 1: the continuing variant, depth 90 (every simulation runs 90 steps: the tree
//              depth is the same for both planners, so the ratio is the per-step overhead).
//
//   AgentStep/<agent>   one real step (act + environment step + observe, end_episode and
//                       reset when an episode ends) of an agent with 1000 simulations, 100
//                       particles, horizon 30: agent 0 knows-structure (IS only), 1
//                       no-reinvigoration, 2 fba-pomcp (amortised reinvigoration, threshold
//                       -10), 3 POMCP on the true model, 4 BA-POMCP. Counter: ms per step.
//   FbaPomcpGridworld/<mode>   FBA-POMCP's search on Gridworld 5x5 (|S| = 150): 1000
//                       simulations, depth 30, c = 1, from 100 prior particles; mode as above.
//   FbaPomcpCollisionAvoidance/<mode>   the same on Collision Avoidance 7x7 (|S| = 343): 1000
//                       simulations, depth 6 (the horizon), c = 1000 (the reward range).
//   GibbsIterationCollisionAvoidance/<episodes>, GibbsIterationGridworld/<episodes>
//                       one reinvigoration Gibbs iteration on Collision Avoidance, Gridworld
//                       (below).
#include <benchmark/benchmark.h>

#include <cstdint>
#include <memory>
#include <vector>

#include "fbrl/bn/random.hpp"
#include "fbrl/domains/collision_avoidance.hpp"
#include "fbrl/domains/gridworld.hpp"
#include "fbrl/domains/simulator.hpp"
#include "fbrl/domains/tabular.hpp"
#include "fbrl/domains/tiger.hpp"
#include "fbrl/inference/bayes_adaptive.hpp"
#include "fbrl/inference/gibbs_chain.hpp"
#include "fbrl/planning/agents.hpp"
#include "fbrl/planning/factored_model.hpp"
#include "fbrl/planning/fba_pomcp.hpp"
#include "fbrl/planning/pomcp.hpp"

namespace {

namespace domains = fbrl::domains;
namespace inference = fbrl::inference;
namespace planning = fbrl::planning;

domains::FactoredDomain factored_tiger(bool continuing) {
  return domains::make_factored_tiger({.k = 7, .episodic = !continuing});
}

planning::PomcpOptions options(bool continuing, std::int64_t sims) {
  return {.exploration = 110.0, .max_depth = continuing ? 90 : 30, .simulations = sims};
}

template <class Model, class Belief>
void run_searches(benchmark::State& state, const Model& model, Belief& belief,
                  const planning::PomcpOptions& opts) {
  planning::Pomcp<Model> planner(model, opts);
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

void PomcpFactoredTiger(benchmark::State& state) {
  const bool continuing = state.range(0) != 0;
  const auto d = factored_tiger(continuing);
  const planning::FactoredModel model(planning::factored_model_spec(d));
  planning::FactoredStateFilter belief{planning::FactoredStatePropagator(model)};
  fbrl::bn::Rng rng(7);
  belief.initialize(
      100,
      [&](planning::FactoredModel::State& x, fbrl::bn::Rng& r) {
        x = model.make_state();
        model.sample_start(x, r);
      },
      rng);
  run_searches(state, model, belief, options(continuing, state.range(1)));
}
BENCHMARK(PomcpFactoredTiger)
    ->Args({0, 1000})
    ->Args({1, 1000})
    ->Args({1, 100000})
    ->Unit(benchmark::kMillisecond);

void FbaPomcpFactoredTiger(benchmark::State& state) {
  const bool continuing = state.range(0) != 0;
  const auto mode = static_cast<planning::FbaCounts>(state.range(1));
  const auto d = factored_tiger(continuing);
  const auto bam = std::make_shared<const inference::BayesAdaptiveModel>(
      planning::bayes_adaptive_spec(d, planning::StructureKnowledge::structure_prior));
  const planning::FbaModel model(bam, d.reward, d.terminal, d.discount, {mode});
  inference::BayesAdaptiveFilter filter{inference::BayesAdaptivePropagator(bam)};
  fbrl::bn::Rng rng(7);
  filter.assign(bam->sample_prior_particles(100, inference::PriorGraphs::sample, rng));
  planning::FbaRootSampler sampler(filter);
  run_searches(state, model, sampler, options(continuing, state.range(2)));
}
BENCHMARK(FbaPomcpFactoredTiger)
    ->Args({0, 0, 1000})
    ->Args({0, 1, 1000})
    ->Args({0, 2, 1000})
    ->Args({1, 0, 1000})
    ->Args({1, 1, 1000})
    ->Args({1, 2, 1000})
    ->Args({1, 0, 100000})
    ->Unit(benchmark::kMillisecond);

// FBA-POMCP's search on `d` from 100 prior particles, counts mode state.range(0).
void fba_search(benchmark::State& state, const domains::FactoredDomain& d,
                const planning::PomcpOptions& opts) {
  const auto bam = std::make_shared<const inference::BayesAdaptiveModel>(
      planning::bayes_adaptive_spec(d, planning::StructureKnowledge::structure_prior));
  const planning::FbaModel model(bam, d.reward, d.terminal, d.discount,
                                 {static_cast<planning::FbaCounts>(state.range(0))});
  inference::BayesAdaptiveFilter filter{inference::BayesAdaptivePropagator(bam)};
  fbrl::bn::Rng rng(7);
  filter.assign(bam->sample_prior_particles(100, inference::PriorGraphs::sample, rng));
  planning::FbaRootSampler sampler(filter);
  run_searches(state, model, sampler, opts);
}

void FbaPomcpGridworld(benchmark::State& state) {
  fba_search(state, domains::make_gridworld(),
             {.exploration = 1.0, .max_depth = 30, .simulations = 1000});
}
BENCHMARK(FbaPomcpGridworld)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);

void FbaPomcpCollisionAvoidance(benchmark::State& state) {
  const auto d = domains::make_collision_avoidance();
  fba_search(state, d,
             {.exploration = d.reward_range, .max_depth = d.horizon, .simulations = 1000});
}
BENCHMARK(FbaPomcpCollisionAvoidance)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);

void AgentStep(benchmark::State& state) {
  const auto d = factored_tiger(false);
  planning::AgentOptions o;
  o.particles = 100;
  o.planner = {.exploration = 110.0, .max_depth = 30, .simulations = 1000};
  o.horizon = 30;
  std::unique_ptr<planning::Agent> agent;
  switch (state.range(0)) {
    case 0:
      agent = planning::make_knows_structure_agent(d, o);
      break;
    case 1:
      agent = planning::make_no_reinvigoration_agent(d, o);
      break;
    case 2:
      agent = planning::make_fba_pomcp_agent(d, o);
      break;
    case 3:
      agent = planning::make_known_model_agent(d, o);
      break;
    default:
      agent = planning::make_ba_pomcp_agent(d, domains::make_tabular_prior(d), o);
      break;
  }
  domains::DomainEnvironment env(d);
  fbrl::bn::Rng rng(11);
  env.reset(rng);
  int t = 0;
  std::int64_t steps = 0;
  for (auto _ : state) {
    const int a = agent->act(rng);
    const auto r = env.step(a, rng);
    agent->observe(a, r.observation, r.reward, r.terminal, rng);
    ++steps;
    if (r.terminal || ++t >= o.horizon) {
      agent->end_episode(rng);
      env.reset(rng);
      t = 0;
    }
  }
  state.counters["steps"] = static_cast<double>(steps);
  state.counters["reinvigorations"] = static_cast<double>(agent->stats().reinvigorations);
}
BENCHMARK(AgentStep)->DenseRange(0, 4)->Unit(benchmark::kMillisecond)->MinTime(2.0);

// One MH-within-Gibbs iteration of FBA-POMCP's reinvigoration, defaults (a block of 8
// episodes), on a history of <episodes> episodes of a uniformly random policy: Collision
// Avoidance 7x7 (343 states, 3 actions), Gridworld 5x5 (150 states, 4 actions). Counter:
// transition CPT rows drawn per iteration.
void gibbs_iteration(benchmark::State& state, const domains::FactoredDomain& d) {
  const inference::BayesAdaptiveModel model(
      planning::bayes_adaptive_spec(d, planning::StructureKnowledge::structure_prior));
  inference::History h(d.observation_space.num_variables());
  domains::DomainEnvironment env(d);
  fbrl::bn::Rng rng(12);
  for (std::int64_t e = 0; e < state.range(0); ++e) {
    env.reset(rng);
    h.begin_episode();
    for (int t = 0; t < d.horizon; ++t) {
      const int a = static_cast<int>(rng.below(static_cast<std::uint64_t>(d.num_actions)));
      const auto r = env.step(a, rng);
      h.add(a, inference::Percept{env.observation(), r.reward, r.terminal});
      if (r.terminal) break;
    }
  }
  inference::BayesAdaptiveGibbs chain(model, h);
  if (!chain.initialize(d.prior_structure, rng)) state.SkipWithError("initialisation failed");
  const std::int64_t rows = chain.transition_rows_drawn();
  for (auto _ : state) chain.iterate(rng);
  state.counters["rows"] = static_cast<double>(chain.transition_rows_drawn() - rows) /
                           static_cast<double>(state.iterations());
}
void GibbsIterationCollisionAvoidance(benchmark::State& state) {
  gibbs_iteration(state, domains::make_collision_avoidance());
}
BENCHMARK(GibbsIterationCollisionAvoidance)
    ->Arg(1)
    ->Arg(10)
    ->Arg(100)
    ->Unit(benchmark::kMicrosecond);
void GibbsIterationGridworld(benchmark::State& state) {
  gibbs_iteration(state, domains::make_gridworld());
}
BENCHMARK(GibbsIterationGridworld)->Arg(1)->Arg(10)->Arg(100)->Unit(benchmark::kMicrosecond);

}  // namespace
