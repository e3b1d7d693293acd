#include <benchmark/benchmark.h>

#include "fbrl/bn/random.hpp"

static void BM_RngUniform(benchmark::State& state) {
  fbrl::bn::Rng rng(1);
  for (auto _ : state) benchmark::DoNotOptimize(rng.uniform());
}
BENCHMARK(BM_RngUniform);
