// Micro-benchmarks of the factored Bayes-adaptive belief: the importance-sampling update per
// particle and the MH-within-Gibbs reinvigoration, on a Factored-Tiger-sized model built here
// from bn pieces (tiger + k uninformative binary features, one binary observation; only
// hear | listen is learned, with every next-state feature a candidate parent).
//
//   build-*/bench/micro/fbrl_inference_bench --benchmark_filter='BA'
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "fbrl/bn/random.hpp"
#include "fbrl/bn/structure_prior.hpp"
#include "fbrl/inference/bayes_adaptive.hpp"
#include "fbrl/inference/reinvigoration.hpp"

namespace {

using namespace fbrl;
using namespace fbrl::inference;

constexpr int kOpenLeft = 0;
constexpr int kOpenRight = 1;
constexpr int kListen = 2;

/// Factored Tiger with k uninformative features (n = k + 1 state features).
BayesAdaptiveSpec factored_tiger_spec(int k) {
  const int n = k + 1;
  BayesAdaptiveSpec spec;
  spec.state_space = bn::FactoredSpace::from_cardinalities(std::vector<int>(n, 2), "f");
  spec.observation_space = bn::FactoredSpace::from_cardinalities(std::vector<int>{2}, "hear");
  spec.num_actions = 3;
  spec.start = bn::Network(bn::TwoSliceStructure({}, std::vector<int>(n, 2)), 1.0);
  bn::StructurePrior open(n, n + 1, 0.0, false);
  bn::StructurePrior listen(n, n + 1, 0.0, false);
  for (int i = 0; i < n; ++i) {
    listen.require_edge(i, i);                   // every feature stays
    listen.set_edge_probability(n + i, n, 0.5);  // hear may depend on any next feature
  }
  spec.structure_prior = {open, open, listen};
  spec.learned.assign(3, std::vector<bool>(n + 1, false));
  spec.learned[kListen][n] = true;
  const double known = 1e4, total = 10.0, p0 = 0.6;
  spec.prior_counts = [=](int a, int j, std::span<const int> parents, bn::CountTable& out) {
    for (int c = 0; c < out.num_configs(); ++c) {
      if (a != kListen) {
        out.set(c, 0, known / 2);
        out.set(c, 1, known / 2);
      } else if (j < n) {  // identity, parent {j}
        out.set(c, c, known);
      } else {
        int pos = -1;
        for (std::size_t q = 0; q < parents.size(); ++q) {
          if (parents[q] == n) pos = static_cast<int>(q);
        }
        if (pos < 0) {
          out.set(c, 0, total / 2);
          out.set(c, 1, total / 2);
        } else {
          const int tiger = (c >> (static_cast<int>(parents.size()) - 1 - pos)) & 1;
          out.set(c, tiger, total * p0);
          out.set(c, 1 - tiger, total * (1 - p0));
        }
      }
    }
  };
  return spec;
}

/// Appends `episodes` episodes of `listens` listens (hear = tiger w.p. 0.85) then an opening.
void add_tiger_episodes(History& h, int episodes, int listens, bn::Rng& rng) {
  for (int e = 0; e < episodes; ++e) {
    h.begin_episode();
    const int tiger = static_cast<int>(rng.below(2));
    for (int t = 0; t < listens; ++t) {
      const int o = rng.uniform() < 0.85 ? tiger : 1 - tiger;
      h.add(kListen, Percept{std::span<const int>(&o, 1), -1.0, false});
    }
    const int o = static_cast<int>(rng.below(2));
    h.add(rng.below(2) == 0 ? kOpenLeft : kOpenRight,
          Percept{std::span<const int>(&o, 1), 10.0, true});
  }
}

/// A real history of `episodes` such episodes.
History tiger_history(const BayesAdaptiveModel& model, int episodes, int listens, bn::Rng& rng) {
  History h(1);
  add_tiger_episodes(h, episodes, listens, rng);
  (void)model;
  return h;
}

// One importance-sampling update (listen, real observation) of N particles, including the
// multinomial resampling; reported per particle.
// range(2) = 1 resamples only when the effective sample size falls below N / 2.
// range(3) = K > 0 starts from a fresh prior belief (untimed) every K updates, as a
// reinvigoration would: resampling then has had at most K updates to concentrate the belief on
// a few ancestors whose copies share counts. K = 0 never does (after the warm-up, the belief
// descends from few ancestors).
void BM_BA_ImportanceSamplingUpdate(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  const auto n = static_cast<std::size_t>(state.range(1));
  const auto fresh = static_cast<std::int64_t>(state.range(3));
  auto model = std::make_shared<const BayesAdaptiveModel>(factored_tiger_spec(k));
  bn::Rng rng(42);
  ParticleFilterOptions options;
  if (state.range(2) != 0) options.when = ResampleWhen::ess_below;
  BayesAdaptiveFilter filter{BayesAdaptivePropagator(model), options};
  filter.assign(model->sample_prior_particles(n, PriorGraphs::sample, rng));
  int tiger = 0;
  auto step = [&] {
    const int o = rng.uniform() < 0.85 ? tiger : 1 - tiger;
    const auto r = filter.update(kListen, Percept{std::span<const int>(&o, 1)}, rng);
    benchmark::DoNotOptimize(r.log_likelihood);
  };
  for (int warm = 0; warm < 50; ++warm) step();
  std::int64_t since_fresh = 0;
  for (auto _ : state) {
    if (fresh > 0 && since_fresh++ == fresh) {
      state.PauseTiming();
      filter.assign(model->sample_prior_particles(n, PriorGraphs::sample, rng));
      since_fresh = 1;
      state.ResumeTiming();
    }
    step();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(n));
  // Seconds per particle (printed with an SI prefix: 95n = 95 ns).
  state.counters["per_particle"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * static_cast<double>(n),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_BA_ImportanceSamplingUpdate)
    ->ArgNames({"k", "particles", "ess", "fresh"})
    ->Args({8, 100, 0, 0})
    ->Args({8, 1000, 0, 0})
    ->Args({8, 1000, 1, 0})
    ->Args({7, 100, 0, 0})
    ->Args({7, 1000, 0, 0})
    ->Args({7, 1000, 0, 4})
    ->Args({8, 1000, 0, 4})
    ->Unit(benchmark::kMicrosecond);

// The propagation alone (no resampling; every particle keeps its own networks after the first
// clone), per particle.
void BM_BA_Propagate(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  auto model = std::make_shared<const BayesAdaptiveModel>(factored_tiger_spec(k));
  bn::Rng rng(43);
  auto particles = model->sample_prior_particles(1000, PriorGraphs::sample, rng);
  std::size_t i = 0;
  for (auto _ : state) {
    const int o = static_cast<int>(rng.below(2));
    auto& x = particles[i];
    benchmark::DoNotOptimize(
        model->propagate(x, kListen, Percept{std::span<const int>(&o, 1)}, rng));
    if (++i == particles.size()) i = 0;
  }
}
BENCHMARK(BM_BA_Propagate)->Arg(8)->Arg(7);

// Reinvigoration of a `particles`-particle belief from a history of `episodes` x (listens + 1)
// steps, `draws` particles per recorded Gibbs iteration.
void BM_BA_Reinvigorate(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  const int episodes = static_cast<int>(state.range(1));
  const bool parallel = state.range(2) != 0;
  const auto num_particles = static_cast<std::size_t>(state.range(3));
  auto model = std::make_shared<const BayesAdaptiveModel>(factored_tiger_spec(k));
  bn::Rng rng(44);
  const History h = tiger_history(*model, episodes, 4, rng);
  auto particles = model->sample_prior_particles(num_particles, PriorGraphs::sample, rng);
  ReinvigorationOptions options;
  options.parallel = parallel;
  options.draws_per_iteration = static_cast<int>(state.range(4));
  std::int64_t iterations = 0;
  for (auto _ : state) {
    const auto r = reinvigorate(*model, h, particles, {}, options, rng);
    iterations += r.iterations;
    benchmark::DoNotOptimize(r.particles.data());
  }
  state.counters["steps"] = static_cast<double>(h.num_steps());
  state.counters["gibbs_iterations"] =
      static_cast<double>(iterations) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_BA_Reinvigorate)
    ->ArgNames({"k", "episodes", "parallel", "particles", "draws"})
    ->Args({7, 20, 0, 100, 1})
    ->Args({7, 20, 1, 100, 1})
    ->Args({8, 20, 0, 100, 1})
    ->Args({8, 20, 1, 100, 1})
    ->Args({7, 20, 0, 100, 5})
    ->Args({7, 20, 0, 1000, 1})
    ->Args({7, 20, 0, 1000, 10})
    ->Unit(benchmark::kMillisecond);

// One Gibbs iteration (graph move, CPT draw, FFBS of the whole history) for 100 steps.
void BM_BA_GibbsIteration(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  auto model = std::make_shared<const BayesAdaptiveModel>(factored_tiger_spec(k));
  bn::Rng rng(45);
  const History h = tiger_history(*model, 20, 4, rng);
  BayesAdaptiveGibbs chain(*model, h);
  std::vector<bn::TwoSliceStructure> graphs;
  for (int a = 0; a < model->num_actions(); ++a) graphs.push_back(model->required_structure(a));
  if (!chain.initialize(graphs, rng)) state.SkipWithError("initialisation failed");
  for (auto _ : state) chain.iterate(rng);
}
BENCHMARK(BM_BA_GibbsIteration)->Arg(7)->Arg(8)->Unit(benchmark::kMicrosecond);

// The whole belief of an agent, per real step: importance sampling with 100 particles plus the
// reinvigorations its likelihood trigger (-10) fires, over `episodes` episodes of four listens
// and an opening (a fixed policy; the tiger is redrawn each episode, hearing is 85% right).
void BM_BA_BeliefPerRealStep(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  const int episodes = static_cast<int>(state.range(1));
  auto model = std::make_shared<const BayesAdaptiveModel>(factored_tiger_spec(k));
  BayesAdaptiveBeliefOptions options;
  options.num_particles = 100;
  options.threshold = -10.0;
  options.reinvigoration.parallel = state.range(2) != 0;
  bn::Rng rng(46);
  std::int64_t steps = 0;
  std::size_t reinvigorations = 0;
  for (auto _ : state) {
    BayesAdaptiveBelief belief(model, options);
    belief.reset(rng);
    for (int e = 0; e < episodes; ++e) {
      belief.begin_episode(rng);
      const int tiger = static_cast<int>(rng.below(2));
      for (int t = 0; t < 4; ++t) {
        const int o = rng.uniform() < 0.85 ? tiger : 1 - tiger;
        (void)belief.update(kListen, Percept{std::span<const int>(&o, 1), -1.0, false}, rng);
      }
      const int o = static_cast<int>(rng.below(2));
      (void)belief.update(kOpenLeft, Percept{std::span<const int>(&o, 1), 10.0, true}, rng);
    }
    steps += 5 * episodes;
    reinvigorations += belief.num_reinvigorations();
  }
  state.counters["per_real_step"] = benchmark::Counter(
      static_cast<double>(steps), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["reinvigorations"] =
      static_cast<double>(reinvigorations) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_BA_BeliefPerRealStep)
    ->Args({7, 20, 0})
    ->Args({7, 60, 0})
    ->Args({7, 60, 1})
    ->Unit(benchmark::kMillisecond);

// A kept-chain reinvigoration (Reinvigorator, persistent) of 100 particles after one more
// episode of 4 listens, from a history of `episodes` episodes: each benchmark iteration appends
// an episode and reinvigorates, so the history grows by the (fixed) 40 iterations. `block` is
// GibbsOptions::episodes_per_iteration (0: every episode). The growth between 50 and 450
// episodes is what the random scan removes.
void BM_BA_ReinvigorateWarm(benchmark::State& state) {
  const int episodes = static_cast<int>(state.range(0));
  auto model = std::make_shared<const BayesAdaptiveModel>(factored_tiger_spec(7));
  bn::Rng rng(45);
  History h(1);
  add_tiger_episodes(h, episodes, 4, rng);
  ReinvigorationOptions options;
  options.parallel = false;
  options.num_particles = 100;
  options.gibbs.episodes_per_iteration = static_cast<int>(state.range(1));
  Reinvigorator reinvigorator(options);
  auto particles = model->sample_prior_particles(100, PriorGraphs::sample, rng);
  particles = reinvigorator.run(*model, h, particles, {}, rng).particles;
  std::int64_t drawn = 0;
  for (auto _ : state) {
    add_tiger_episodes(h, 1, 4, rng);
    const auto r = reinvigorator.run(*model, h, particles, {}, rng);
    drawn += r.episodes_drawn;
    benchmark::DoNotOptimize(r.particles.data());
  }
  state.counters["episodes_drawn"] =
      static_cast<double>(drawn) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_BA_ReinvigorateWarm)
    ->ArgNames({"episodes", "block"})
    ->Args({50, 0})
    ->Args({450, 0})
    ->Args({50, 8})
    ->Args({450, 8})
    ->Iterations(40)
    ->Unit(benchmark::kMillisecond);

}  // namespace
