// Tutorial: fbrl::inference on its own. Track and smooth a hidden Markov model whose dynamics
// are a two-slice Bayes net.
//
//   example_inference_hmm [STEPS] [PARTICLES] [SEED]
//
// The model: two hidden features, `season` (summer, winter; it changes with probability 0.05 a
// step) and `weather` (sun, cloud, rain; it depends on the weather before and on the season
// now), and one observation, whether people carry umbrellas (mostly when it rains). The program
//   1. writes the model as a bn::Network (inputs: the features at t; outputs: the features at
//      t+1, then the observation) and simulates a history from it;
//   2. turns the network into an HMM (a sparse kernel over the 6 joint states and one emission
//      row per observation value) and runs forward-backward: the exact filtering and smoothing
//      distributions and the log-likelihood of the history;
//   3. runs an importance-sampling particle filter on the same history and compares its final
//      belief and its likelihood estimate with the exact ones;
//   4. draws whole state sequences with FFBS and compares their frequencies at the middle step
//      with the exact smoothing marginal.
// The exit status is 1 when an approximation is further from the exact answer than its bound
// (stated where it is checked), 2 on bad arguments.
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <span>
#include <vector>

#include "fbrl/bn/network.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/bn/structure.hpp"
#include "fbrl/inference/forward_backward.hpp"
#include "fbrl/inference/network_hmm.hpp"
#include "fbrl/inference/particle_filter.hpp"

namespace bn = fbrl::bn;
namespace inference = fbrl::inference;

namespace {

// Node ids: inputs season (0), weather (1); outputs season' (node 2), weather' (node 3),
// umbrellas (node 4). Output indices are node id - 2.
constexpr int kSeasons = 2, kWeathers = 3;
constexpr int kNumStates = kSeasons * kWeathers;
using Nodes = std::array<int, 5>;  // a full assignment [s, s', o] of one step

bn::Network make_model() {
  bn::TwoSliceStructure st({kSeasons, kWeathers}, {kSeasons, kWeathers, 2});
  st.set_parents(0, {0});     // season' <- season
  st.set_parents(1, {1, 2});  // weather' <- weather, season'
  st.set_parents(2, {3});     // umbrellas <- weather'
  bn::Network net(st);
  // Rows are indexed by the parent configuration, first parent most significant.
  const double stay = 0.95;
  net.table(0).set_row(0, std::array{stay, 1 - stay});
  net.table(0).set_row(1, std::array{1 - stay, stay});
  // weather' given (weather, season'): summer drifts to sun, winter to rain.
  const double next_weather[kWeathers][kSeasons][kWeathers] = {
      {{0.8, 0.15, 0.05}, {0.5, 0.3, 0.2}},  // from sun, in summer / winter
      {{0.5, 0.3, 0.2}, {0.2, 0.4, 0.4}},    // from cloud
      {{0.4, 0.3, 0.3}, {0.1, 0.3, 0.6}}};   // from rain
  for (int w = 0; w < kWeathers; ++w) {
    for (int s = 0; s < kSeasons; ++s) net.table(1).set_row(w * kSeasons + s, next_weather[w][s]);
  }
  net.table(2).set_row(0, std::array{0.9, 0.1});  // sun: 10% carry umbrellas
  net.table(2).set_row(1, std::array{0.6, 0.4});  // cloud
  net.table(2).set_row(2, std::array{0.1, 0.9});  // rain
  net.validate_probabilities();
  return net;
}

// The joint state index NetworkHmmBuilder uses: feature 0 (season) most significant.
int flat_state(int season, int weather) { return season * kWeathers + weather; }

double total_variation(std::span<const double> p, std::span<const double> q) {
  double d = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) d += std::abs(p[i] - q[i]);
  return d / 2;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const int steps = argc > 1 ? std::atoi(argv[1]) : 40;
    const int particles = argc > 2 ? std::atoi(argv[2]) : 20000;
    const std::uint64_t seed = argc > 3 ? std::strtoull(argv[3], nullptr, 10) : 1;
    if (steps < 2 || particles < 100) {
      std::fprintf(stderr, "usage: %s [STEPS >= 2] [PARTICLES >= 100] [SEED]\n", argv[0]);
      return 2;
    }
    const bn::Network model = make_model();
    bn::Rng rng(seed);

    // 1. A history: a uniform start state, then `steps` steps of the network. Only the
    // observations are kept; the true states are printed for comparison.
    Nodes x{};
    x[0] = static_cast<int>(rng.uniform() * kSeasons);
    x[1] = static_cast<int>(rng.uniform() * kWeathers);
    std::vector<int> observations;
    std::vector<int> true_states;
    for (int t = 0; t < steps; ++t) {
      model.sample_outputs(x, rng);
      x[0] = x[2];
      x[1] = x[3];
      observations.push_back(x[4]);
      true_states.push_back(flat_state(x[0], x[1]));
    }

    // 2. The HMM of the network: kernel 0 is the transition, emission row o is p(o | s').
    inference::NetworkHmmBuilder builder(std::array{kSeasons, kWeathers});
    inference::HiddenMarkovModel hmm(builder.num_states(), /*num_kernels=*/1, /*num_emissions=*/2);
    builder.build_kernel(model, hmm.kernel(0));
    for (int o = 0; o < 2; ++o) builder.fill_emission(model, std::array{o}, hmm.emission(o));
    const std::vector<double> start(kNumStates, 1.0 / kNumStates);
    const std::vector<int> kernels(static_cast<std::size_t>(steps), 0);
    const inference::EpisodeView episode{start, kernels, observations};
    inference::ForwardBackward fb;
    const inference::HmmResult exact = fb.smooth(hmm, episode);
    if (!exact) {
      std::fprintf(stderr, "the history is impossible under the model\n");
      return 1;
    }
    std::printf("%d steps: exact log-likelihood %.4f\n", steps, exact.log_likelihood);

    // 3. A bootstrap particle filter. The propagator moves a particle one step with the
    // network and returns the probability of the real observation (its weight factor).
    auto propagate = [&](Nodes& p, const int& /*action*/, const int& o, bn::Rng& r) {
      model.sample_outputs(p, r);  // draws s' and a simulated observation (ignored)
      p[0] = p[2];
      p[1] = p[3];
      return hmm.emission(o)[static_cast<std::size_t>(flat_state(p[0], p[1]))];
    };
    inference::ParticleFilterOptions options;
    options.scheme = inference::ResamplingScheme::systematic;
    inference::ParticleFilter<Nodes, decltype(propagate)> filter(propagate, options);
    filter.initialize(
        static_cast<std::size_t>(particles),
        [](Nodes& p, bn::Rng& r) {
          p = {};
          p[0] = static_cast<int>(r.uniform() * kSeasons);
          p[1] = static_cast<int>(r.uniform() * kWeathers);
        },
        rng);
    double log_likelihood = 0.0;
    for (const int o : observations) log_likelihood += filter.update(0, o, rng).log_likelihood;
    std::vector<double> belief(kNumStates, 0.0);
    for (int s = 0; s < kNumStates; ++s) {
      belief[static_cast<std::size_t>(s)] = filter.expectation(
          [s](const Nodes& p) { return flat_state(p[0], p[1]) == s ? 1.0 : 0.0; });
    }
    const auto final_exact = fb.filtered(static_cast<std::size_t>(steps));
    const double tv_filter = total_variation(belief, final_exact);
    std::printf("last step: true state %d; p(state) exact / particle filter:\n",
                true_states.back());
    const char* const weather_names[] = {"sun", "cloud", "rain"};
    for (int s = 0; s < kNumStates; ++s) {
      std::printf("  state %d (%s, %s): %.3f / %.3f\n", s, s / kWeathers ? "winter" : "summer",
                  weather_names[s % kWeathers], final_exact[static_cast<std::size_t>(s)],
                  belief[static_cast<std::size_t>(s)]);
    }
    std::printf("particle filter: log-likelihood estimate %.4f, total variation %.4f\n",
                log_likelihood, tv_filter);

    // 4. FFBS: one forward pass, then as many backward draws as wanted. The share of draws in
    // winter at the middle step estimates the smoothing marginal p(season_t = winter | all).
    const int draws = 4000;
    const auto middle = static_cast<std::size_t>(steps / 2);
    std::vector<int> sequence(static_cast<std::size_t>(steps) + 1);
    fb.sample(hmm, episode, rng, sequence);  // forward pass and the first draw
    int winter = 0;
    for (int k = 0; k < draws; ++k) {
      if (k > 0) fb.sample_backward(hmm, episode, rng, sequence);
      winter += sequence[middle] / kWeathers;
    }
    fb.smooth(hmm, episode);  // sample() replaced the smoothing pass; redo it to read gamma
    double winter_exact = 0.0;
    for (int w = 0; w < kWeathers; ++w) {
      winter_exact += fb.smoothed(middle)[static_cast<std::size_t>(flat_state(1, w))];
    }
    const double winter_ffbs = static_cast<double>(winter) / draws;
    std::printf("step %zu: p(winter | all observations) exact %.3f, FFBS (%d draws) %.3f\n", middle,
                winter_exact, draws, winter_ffbs);

    // The bounds. FFBS draws are independent, so the share has standard deviation at most
    // 0.5 / sqrt(draws) = 0.0079; 0.05 is more than 6 of them. The particle filter's total
    // variation over 6 states with N iid draws is about sum_s sqrt(p_s / N) / 2 <= 0.009 at
    // N = 20000; resampling at every step inflates the variance by a small factor, so 0.05
    // leaves room for it at the default settings.
    bool ok = true;
    if (std::abs(winter_ffbs - winter_exact) > 0.05) {
      std::fprintf(stderr, "FFBS is off by more than 0.05\n");
      ok = false;
    }
    if (particles >= 20000 && tv_filter > 0.05) {
      std::fprintf(stderr, "the particle filter is off by more than 0.05 in total variation\n");
      ok = false;
    }
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
}
