// The reinvigoration's step-3 kernels on SysAdmin: one sweep over a 30-step episode (drawn from
// the true model with uniformly random actions) under the true CPTs, for n machines.
//
//   fbrl_inference_bench --benchmark_filter=BM_StateSampler --benchmark_counters_tabular=true
//
// flat: FFBS over the joint state (DbnHmm; the kernels are built once, outside the timing; n <= 10
// only, as the chain allows). blocked: one blocked Gibbs sweep (one-machine blocks).
// pgas: one conditional SMC pass with 16 particles. The counter `evaluations` (CPT reads and
// evidence calls per sweep, blocked and pgas) and `nonzeros` (flat kernel entries) do not
// depend on the machine's load.
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "fbrl/bn/random.hpp"
#include "fbrl/domains/sysadmin.hpp"
#include "fbrl/inference/dbn_hmm.hpp"
#include "fbrl/inference/state_sampler.hpp"

namespace fi = fbrl::inference;

namespace {

struct Episode {
  fbrl::domains::FactoredDomain domain;
  fi::History history;
  std::vector<int> values;  // (T + 1) x n: the true states, a feasible start for the samplers
};

Episode sysadmin_episode(int machines, int steps) {
  Episode ep{fbrl::domains::make_sysadmin({.machines = machines}), fi::History(machines), {}};
  const auto& d = ep.domain;
  const auto n = static_cast<std::size_t>(d.state_space.num_variables());
  const auto m = static_cast<std::size_t>(d.observation_space.num_variables());
  fbrl::bn::Rng rng(20261223);
  std::vector<int> node(2 * n + m);
  std::vector<int> state(n);
  d.start.sample_outputs(state, rng);
  ep.values.assign(state.begin(), state.end());
  ep.history.begin_episode();
  for (int t = 0; t < steps; ++t) {
    const int a = static_cast<int>(rng.below(static_cast<std::uint64_t>(d.num_actions)));
    std::copy(state.begin(), state.end(), node.begin());
    d.true_model[static_cast<std::size_t>(a)].sample_outputs(node, rng);
    std::copy(node.begin() + static_cast<std::ptrdiff_t>(n),
              node.begin() + static_cast<std::ptrdiff_t>(2 * n), state.begin());
    ep.values.insert(ep.values.end(), state.begin(), state.end());
    ep.history.add(a, fi::Percept{std::span<const int>(node).subspan(2 * n, m), 0.0, false});
  }
  return ep;
}

std::vector<const fbrl::bn::Network*> pointers(const std::vector<fbrl::bn::Network>& nets) {
  std::vector<const fbrl::bn::Network*> out;
  for (const auto& net : nets) out.push_back(&net);
  return out;
}

// Sweeps episode 0 of `ep` once per iteration (the chain moves on from the true states) and
// records the counter `evaluations` per sweep. `Sampler` is BlockedStateSampler or
// PgasStateSampler, set up on `ep`.
template <class Sampler>
void time_sweeps(benchmark::State& bench, Sampler& sampler, Episode& ep, std::uint64_t seed) {
  fbrl::bn::Rng rng(seed);
  std::int64_t sweeps = 0;
  for (auto _ : bench) {
    benchmark::DoNotOptimize(sampler.sweep(0, ep.values, rng));
    ++sweeps;
  }
  bench.counters["evaluations"] =
      static_cast<double>(sampler.factor_evaluations()) / static_cast<double>(sweeps);
}

void BM_StateSamplerFlat(benchmark::State& bench) {
  const int n = static_cast<int>(bench.range(0));
  if (n > 10) {
    bench.SkipWithError("flat refuses n > 10 (its kernels exceed 2^23 nonzeros)");
    return;
  }
  Episode ep = sysadmin_episode(n, 30);
  const auto& d = ep.domain;
  const std::vector<int> cards(d.state_space.cardinalities().begin(),
                               d.state_space.cardinalities().end());
  const std::vector<int> obs(d.observation_space.cardinalities().begin(),
                             d.observation_space.cardinalities().end());
  fi::DbnHmm hmm(cards, obs, d.num_actions, d.start, ep.history);
  for (int a = 0; a < d.num_actions; ++a) hmm.set_action_model(a, d.true_model[a]);
  std::vector<int> states(31);
  fbrl::bn::Rng rng(1);
  for (auto _ : bench) benchmark::DoNotOptimize(hmm.sample(0, rng, states));
  bench.counters["nonzeros"] = static_cast<double>(hmm.num_kernel_nonzeros());
}

void BM_StateSamplerBlocked(benchmark::State& bench) {
  const int n = static_cast<int>(bench.range(0));
  Episode ep = sysadmin_episode(n, 30);
  const auto& d = ep.domain;
  const auto cards = d.state_space.cardinalities();
  fi::BlockedStateSampler sampler(cards, d.start, ep.history, {},
                                  fi::derive_state_blocks(n, d.start, pointers(d.true_model)));
  sampler.set_networks(d.true_model);
  time_sweeps(bench, sampler, ep, 2);
  bench.counters["blocks"] = static_cast<double>(sampler.blocks().size());
}

void BM_StateSamplerPgas(benchmark::State& bench) {
  const int n = static_cast<int>(bench.range(0));
  Episode ep = sysadmin_episode(n, 30);
  const auto& d = ep.domain;
  fi::PgasStateSampler sampler(d.state_space.cardinalities(), d.start, ep.history, {}, 16);
  sampler.set_networks(d.true_model);
  time_sweeps(bench, sampler, ep, 3);
}

// The machine counts n every sampler is run at (flat skips n > 10).
void machine_counts(benchmark::internal::Benchmark* b) {
  b->ArgName("n");
  for (int n : {4, 8, 10, 16, 32, 50}) b->Arg(n);
  b->Unit(benchmark::kMicrosecond);
}

}  // namespace

BENCHMARK(BM_StateSamplerFlat)->Name("BM_StateSampler/flat")->Apply(machine_counts);
BENCHMARK(BM_StateSamplerBlocked)->Name("BM_StateSampler/blocked")->Apply(machine_counts);
BENCHMARK(BM_StateSamplerPgas)->Name("BM_StateSampler/pgas")->Apply(machine_counts);
