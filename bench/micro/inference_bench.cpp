// Micro-benchmarks of fbrl::inference: the importance-sampling update per particle on a
// Factored-Tiger-sized particle, FFBS over a 256-state factored HMM, resampling, kernel builds.
//
//   fbrl_inference_bench --benchmark_filter=. --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "fbrl/bn/network.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/inference/forward_backward.hpp"
#include "fbrl/inference/network_hmm.hpp"
#include "fbrl/inference/particle_filter.hpp"
#include "fbrl/inference/resampling.hpp"

namespace fi = fbrl::inference;

namespace {

// ---- A Factored-Tiger-sized DBN step, hand-written -------------------------------------
// 9 binary state features; feature f has parents {f, f-1} (feature 0: {0}); P(next_f = 1) is
// read from a 4-entry CPT. One binary observation node with parent {feature 0} (the tiger).
struct ToyDbn {
  std::array<std::array<double, 4>, 9> p1{};
  std::array<double, 2> obs1{0.15, 0.85};
  ToyDbn() {
    for (int f = 0; f < 9; ++f) p1[f] = {0.02, 0.1, 0.9, 0.98};
  }
};

struct ToyParticle {
  std::array<std::uint8_t, 9> x{};
};

struct ToyPropagator {
  const ToyDbn* dbn;
  double operator()(ToyParticle& p, const int&, const int& o, fbrl::bn::Rng& rng) const {
    std::array<std::uint8_t, 9> next{};
    for (int f = 0; f < 9; ++f) {
      const int config = 2 * p.x[f] + (f > 0 ? p.x[f - 1] : 0);
      next[f] = rng.uniform() < dbn->p1[f][config] ? 1 : 0;
    }
    p.x = next;
    const double q = dbn->obs1[p.x[0]];
    return o ? q : 1.0 - q;
  }
};

void BM_IsUpdateToyDbn(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const auto scheme = static_cast<fi::ResamplingScheme>(state.range(1));
  ToyDbn dbn;
  fi::ParticleFilterOptions opt;
  opt.scheme = scheme;
  fi::ParticleFilter<ToyParticle, ToyPropagator> pf(ToyPropagator{&dbn}, opt);
  fbrl::bn::Rng rng(7);
  pf.initialize(
      n,
      [](ToyParticle& p, fbrl::bn::Rng& g) {
        for (auto& v : p.x) v = static_cast<std::uint8_t>(g.below(2));
      },
      rng);
  int o = 0;
  for (auto _ : state) {
    auto r = pf.update(2, o, rng);
    benchmark::DoNotOptimize(r);
    o ^= 1;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(n));
  state.counters["ns_per_particle"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * static_cast<double>(n),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.SetLabel(std::string(fi::to_string(scheme)));
}
BENCHMARK(BM_IsUpdateToyDbn)->ArgsProduct({{100, 1000}, {0, 2}})->ArgNames({"particles", "scheme"});

// ---- The same step through bn::Network (Factored Tiger's listen DBN) --------------------
// Inputs 0..8 (tiger, 8 more features... here 9 features in all), outputs 0..8 the next state
// (parent: itself), output 9 the observation (parent: next tiger). Count tables as in the
// domain's prior: large counts on the known parts, (6, 4) on the observation.
fbrl::bn::Network tiger_listen_network() {
  std::vector<int> in(9, 2), out(10, 2);
  fbrl::bn::TwoSliceStructure st(in, out);
  for (int f = 0; f < 9; ++f) st.set_parents(f, {f});
  st.set_parents(9, {9});  // node id of output 0 (next tiger)
  fbrl::bn::Network net(st);
  for (int f = 0; f < 9; ++f) {
    net.table(f).set_row(0, std::vector<double>{1e4, 0.0});
    net.table(f).set_row(1, std::vector<double>{0.0, 1e4});
  }
  net.table(9).set_row(0, std::vector<double>{6.0, 4.0});
  net.table(9).set_row(1, std::vector<double>{4.0, 6.0});
  return net;
}

struct NetParticle {
  std::array<int, 19> values{};  // 9 inputs, 9 next-state outputs, 1 observation
};

struct NetPropagator {
  const fbrl::bn::Network* net;
  double operator()(NetParticle& p, const int&, const int& o, fbrl::bn::Rng& rng) const {
    for (int f = 0; f < 9; ++f) p.values[f] = p.values[9 + f];  // s <- s'
    net->sample_outputs(p.values, rng);  // samples s' (and a simulated o, overwritten below)
    p.values[18] = o;
    const auto& st = net->structure();
    return net->table(9).expected(st.parent_config(9, p.values), o);
  }
};

void BM_IsUpdateNetwork(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const auto net = tiger_listen_network();
  fi::ParticleFilterOptions opt;
  opt.scheme = static_cast<fi::ResamplingScheme>(state.range(1));
  fi::ParticleFilter<NetParticle, NetPropagator> pf(NetPropagator{&net}, opt);
  fbrl::bn::Rng rng(8);
  pf.initialize(
      n,
      [](NetParticle& p, fbrl::bn::Rng& g) {
        for (int f = 0; f < 9; ++f) p.values[9 + f] = static_cast<int>(g.below(2));
      },
      rng);
  int o = 0;
  for (auto _ : state) {
    auto r = pf.update(2, o, rng);
    benchmark::DoNotOptimize(r);
    o ^= 1;
  }
  state.counters["ns_per_particle"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * static_cast<double>(n),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.SetLabel(std::string(fi::to_string(opt.scheme)));
}
BENCHMARK(BM_IsUpdateNetwork)
    ->ArgsProduct({{100, 1000}, {0, 2}})
    ->ArgNames({"particles", "scheme"});

// ---- FFBS over a 256-state factored HMM ------------------------------------------------
// 8 binary features. Under action a, `noisy` features are stochastic given (self, neighbour);
// the rest copy themselves, so every state has 2^noisy successors. One binary observation with
// parents {next_0, next_1}. Episodes are sampled from the model.
struct FactoredHmm {
  static constexpr int F = 8;
  static constexpr int S = 256;
  static constexpr int A = 2;
  fi::HiddenMarkovModel model{S, A, 2 * A};
  std::array<double, 4> o1{0.1, 0.4, 0.7, 0.95};
  std::vector<int> kernels, emissions;
  std::vector<double> initial = std::vector<double>(S, 1.0 / S);

  FactoredHmm(int noisy, std::size_t steps) {
    std::vector<int> cards(F, 2), ws(F);
    fi::FactoredSuccessorEnumerator en(cards);
    std::array<std::array<double, 2>, F> rows{};
    for (int a = 0; a < A; ++a) {
      fi::build_factored_kernel(
          model.kernel(a), en, ws,
          [&](std::span<const int> cur, int f, std::span<const int>) -> std::span<const double> {
            // Action a makes features a*noisy .. a*noisy+noisy-1 (mod F) noisy.
            const bool is_noisy = ((f - a * noisy) % F + F) % F < noisy;
            const int self = cur[f];
            if (!is_noisy) {
              rows[f] = {self ? 0.0 : 1.0, self ? 1.0 : 0.0};
            } else {
              const double q = 0.1 + 0.6 * self + 0.2 * cur[(f + 1) % F];
              rows[f] = {1.0 - q, q};
            }
            return rows[f];
          });
      for (int o = 0; o < 2; ++o) {
        auto e = model.emission(2 * a + o);
        for (int s = 0; s < S; ++s) {
          const double q = o1[2 * ((s >> 7) & 1) + ((s >> 6) & 1)];
          e[s] = o ? q : 1.0 - q;
        }
      }
    }
    // Sample an episode.
    fbrl::bn::Rng rng(11);
    int s = static_cast<int>(rng.below(S));
    for (std::size_t t = 0; t < steps; ++t) {
      const int a = static_cast<int>(rng.below(A));
      const auto succ = model.kernel(a).successors(s);
      double u = rng.uniform(), c = 0.0;
      for (std::size_t j = 0; j < succ.size(); ++j) {
        c += succ.probabilities[j];
        s = succ.states[j];
        if (u < c) break;
      }
      const double q = o1[2 * ((s >> 7) & 1) + ((s >> 6) & 1)];
      const int o = rng.uniform() < q ? 1 : 0;
      kernels.push_back(a);
      emissions.push_back(2 * a + o);
    }
  }
  fi::EpisodeView view() const { return {initial, kernels, emissions}; }
};

// known4 = 1: the start pins features 4..7, which no action makes noisy, so alpha lives on at
// most 16 of the 256 states and the forward pass gathers only where one step reaches.
void BM_Ffbs256(benchmark::State& state) {
  const int noisy = static_cast<int>(state.range(0));
  const auto steps = static_cast<std::size_t>(state.range(1));
  FactoredHmm hmm(noisy, steps);
  if (state.range(2) != 0) {
    for (int s = 0; s < FactoredHmm::S; ++s) hmm.initial[s] = (s & 15) == 0 ? 1.0 / 16 : 0.0;
  }
  fi::ForwardBackward fb;
  std::vector<int> seq(steps + 1);
  fbrl::bn::Rng rng(3);
  for (auto _ : state) {
    auto r = fb.sample(hmm.model, hmm.view(), rng, seq);
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(seq.data());
  }
  state.counters["nnz_per_state"] =
      static_cast<double>(hmm.model.kernel(0).num_nonzeros()) / FactoredHmm::S;
}
BENCHMARK(BM_Ffbs256)
    ->ArgsProduct({{0, 1, 2, 4}, {1000}, {0, 1}})
    ->ArgNames({"noisy", "steps", "known4"})
    ->Unit(benchmark::kMicrosecond);

void BM_Smooth256(benchmark::State& state) {
  const FactoredHmm hmm(static_cast<int>(state.range(0)), 1000);
  fi::ForwardBackward fb;
  for (auto _ : state) {
    auto r = fb.smooth(hmm.model, hmm.view());
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_Smooth256)->Arg(2)->ArgName("noisy")->Unit(benchmark::kMicrosecond);

// Many sequences from one forward pass (sample_backward only).
void BM_BackwardDraw256(benchmark::State& state) {
  const FactoredHmm hmm(2, 1000);
  fi::ForwardBackward fb;
  (void)fb.forward(hmm.model, hmm.view());
  std::vector<int> seq(1001);
  fbrl::bn::Rng rng(4);
  for (auto _ : state) {
    fb.sample_backward(hmm.model, hmm.view(), rng, seq);
    benchmark::DoNotOptimize(seq.data());
  }
}
BENCHMARK(BM_BackwardDraw256)->Unit(benchmark::kMicrosecond);

// ---- Kernel construction from a bn::Network (once per Gibbs iteration and action) ------
void BM_NetworkKernelBuild256(benchmark::State& state) {
  const int noisy = static_cast<int>(state.range(0));
  std::vector<int> in(8, 2), out(9, 2);
  fbrl::bn::TwoSliceStructure st(in, out);
  for (int f = 0; f < 8; ++f) st.set_parents(f, {f, (f + 1) % 8});
  st.set_parents(8, {8, 9});
  fbrl::bn::Network net(st);
  for (int f = 0; f < 8; ++f) {
    const auto parents = net.structure().parents(f);
    const auto strides = net.structure().parent_strides(f);
    for (int xs = 0; xs < 2; ++xs) {
      for (int xn = 0; xn < 2; ++xn) {
        int config = 0;
        for (std::size_t k = 0; k < parents.size(); ++k) {
          config += (parents[k] == f ? xs : xn) * strides[k];
        }
        if (f < noisy) {
          const double q = 0.1 + 0.6 * xs + 0.2 * xn;
          net.table(f).set_row(config, std::vector<double>{10 * (1 - q), 10 * q});
        } else {
          net.table(f).set_row(config, std::vector<double>{xs ? 0.0 : 1.0, xs ? 1.0 : 0.0});
        }
      }
    }
  }
  for (int c = 0; c < 4; ++c) net.table(8).set_row(c, std::vector<double>{0.5, 0.5});
  fi::NetworkHmmBuilder builder(in);
  fi::SparseKernel k;
  std::vector<double> e(256);
  const std::vector<int> observation{1};
  for (auto _ : state) {
    builder.build_kernel(net, k);
    builder.fill_emission(net, observation, e);
    benchmark::DoNotOptimize(k.num_nonzeros());
    benchmark::DoNotOptimize(e.data());
  }
  state.counters["nnz"] = static_cast<double>(k.num_nonzeros());
}
BENCHMARK(BM_NetworkKernelBuild256)
    ->Arg(2)
    ->Arg(4)
    ->ArgName("noisy")
    ->Unit(benchmark::kMicrosecond);

// ---- Resampling alone -------------------------------------------------------------------
void BM_Resample(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const auto scheme = static_cast<fi::ResamplingScheme>(state.range(1));
  fbrl::bn::Rng rng(5);
  std::vector<double> w(n);
  for (auto& v : w) v = rng.uniform();
  std::vector<std::uint32_t> anc(n);
  std::vector<double> workspace(n + 1);
  for (auto _ : state) {
    fi::resample(scheme, w, anc, rng, workspace);
    benchmark::DoNotOptimize(anc.data());
  }
  state.counters["ns_per_particle"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * static_cast<double>(n),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.SetLabel(std::string(fi::to_string(scheme)));
}
BENCHMARK(BM_Resample)->ArgsProduct({{1000}, {0, 1, 2}})->ArgNames({"particles", "scheme"});

}  // namespace
