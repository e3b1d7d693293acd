// A tiny factored HMM with two actions, shared by the inference tests as an exactness oracle.
//
// F binary state features (F = 2 or 3), a binary observation. Under action a, next-state feature
// f has parents {f, (f + 1) mod F} in slice t; its CPT mixes deterministic rows (zeros) and noisy
// ones, so the kernels are sparse. The observation depends on next-state features 0 and 1 and is
// impossible (probability 0) for some of their values. Everything is also available densely
// (transition(a, s, s'), emission(a, o, s')) for brute-force enumeration.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "fbrl/bn/random.hpp"
#include "fbrl/inference/forward_backward.hpp"

namespace fbrl::testing {

struct TinyHmm {
  int F = 3;
  int S = 8;
  static constexpr int A = 2;

  // p1[a][f][config] = P(next_f = 1 | current_f, current_{f+1}); config = 2 x_f + x_{f+1}.
  std::array<std::array<std::array<double, 4>, 3>, A> p1{};
  // o1[a][config] = P(o = 1 | next_0, next_1), config = 2 x_0' + x_1'.
  std::array<std::array<double, 4>, A> o1{};

  explicit TinyHmm(int features = 3) : F(features), S(1 << features) {
    // Action 0: feature 1 copies itself; the others mostly copy, flip with their neighbour.
    // State 0 (all features 0) is absorbing under action 0.
    p1[0][0] = {0.0, 0.3, 1.0, 0.8};
    p1[0][1] = {0.0, 0.0, 1.0, 1.0};
    p1[0][2] = {0.0, 0.5, 0.9, 1.0};
    // Action 1: resets towards 0 with some determinism.
    p1[1][0] = {0.2, 0.0, 0.5, 0.0};
    p1[1][1] = {0.0, 0.6, 0.0, 1.0};
    p1[1][2] = {1.0, 0.0, 0.4, 0.0};
    // Observations: o = 1 is impossible when next_0 = next_1 = 0 (action 0) or when next_0 = 1,
    // next_1 = 1 (action 1, o = 0 impossible there).
    o1[0] = {0.0, 0.3, 0.7, 0.9};
    o1[1] = {0.2, 0.5, 0.6, 1.0};
  }

  [[nodiscard]] int bit(int s, int f) const { return (s >> (F - 1 - f)) & 1; }

  [[nodiscard]] double feature_p1(int a, int f, int s) const {
    const int g = (f + 1) % F;
    return p1[a][f][2 * bit(s, f) + bit(s, g)];
  }

  [[nodiscard]] double transition(int a, int s, int s_next) const {
    double p = 1.0;
    for (int f = 0; f < F; ++f) {
      const double q = feature_p1(a, f, s);
      p *= bit(s_next, f) ? q : 1.0 - q;
    }
    return p;
  }

  [[nodiscard]] double emission(int a, int o, int s_next) const {
    const double q = o1[a][2 * bit(s_next, 0) + bit(s_next, 1)];
    return o ? q : 1.0 - q;
  }

  [[nodiscard]] int sample_next(int a, int s, fbrl::bn::Rng& rng) const {
    int n = 0;
    for (int f = 0; f < F; ++f) n = 2 * n + (rng.uniform() < feature_p1(a, f, s) ? 1 : 0);
    return n;
  }

  [[nodiscard]] int sample_observation(int a, int s_next, fbrl::bn::Rng& rng) const {
    return rng.uniform() < o1[a][2 * bit(s_next, 0) + bit(s_next, 1)] ? 1 : 0;
  }

  /// Kernels 0..A-1 (one per action) built with the factored enumerator, and emission rows
  /// 2 a + o.
  void build(fbrl::inference::HiddenMarkovModel& model) const {
    model = fbrl::inference::HiddenMarkovModel(S, A, 2 * A);
    std::vector<int> cards(static_cast<std::size_t>(F), 2);
    fbrl::inference::FactoredSuccessorEnumerator en(cards);
    std::vector<int> ws(static_cast<std::size_t>(F));
    std::vector<std::array<double, 2>> rows(static_cast<std::size_t>(F));
    for (int a = 0; a < A; ++a) {
      fbrl::inference::build_factored_kernel(
          model.kernel(a), en, ws,
          [&](std::span<const int> cur, int f, std::span<const int>) -> std::span<const double> {
            const int g = (f + 1) % F;
            const double q = p1[a][f][2 * cur[f] + cur[g]];
            rows[f] = {1.0 - q, q};
            return rows[f];
          });
      for (int o = 0; o < 2; ++o) {
        auto e = model.emission(2 * a + o);
        for (int s = 0; s < S; ++s) e[s] = emission(a, o, s);
      }
    }
  }
};

/// An action-observation episode of the tiny HMM and its initial distribution.
struct TinyEpisode {
  std::vector<double> initial;
  std::vector<int> actions;       // a_0..a_{T-1}
  std::vector<int> observations;  // o_1..o_T
  std::vector<int> emission_ids;  // 2 a + o

  fbrl::inference::EpisodeView view() const { return {initial, actions, emission_ids}; }
  void finish() {
    emission_ids.resize(actions.size());
    for (std::size_t t = 0; t < actions.size(); ++t) {
      emission_ids[t] = 2 * actions[t] + observations[t];
    }
  }
};

/// Brute force over every state sequence: the likelihood, the filtering and smoothing marginals.
struct BruteForce {
  double likelihood = 0.0;
  std::vector<std::vector<double>> smoothed;  // [t][s]
  std::vector<std::vector<double>> filtered;  // [t][s]
  std::vector<double> sequence_posterior;     // indexed by the base-S code of (s_0, ..., s_T)

  BruteForce(const TinyHmm& m, const TinyEpisode& ep) {
    const std::size_t T = ep.actions.size();
    const auto S = static_cast<std::size_t>(m.S);
    smoothed.assign(T + 1, std::vector<double>(S, 0.0));
    filtered.assign(T + 1, std::vector<double>(S, 0.0));
    std::size_t num_seq = 1;
    for (std::size_t t = 0; t <= T; ++t) num_seq *= S;
    sequence_posterior.assign(num_seq, 0.0);
    // Filtering at t: enumerate prefixes s_0..s_t (joint of the prefix and the evidence to t).
    for (std::size_t t = 0; t <= T; ++t) {
      std::size_t n = 1;
      for (std::size_t u = 0; u <= t; ++u) n *= S;
      double z = 0.0;
      for (std::size_t code = 0; code < n; ++code) {
        const double p = joint(m, ep, code, t);
        const std::size_t last = code % S;
        filtered[t][last] += p;
        z += p;
      }
      for (auto& v : filtered[t]) v = z > 0 ? v / z : 0.0;
    }
    for (std::size_t code = 0; code < num_seq; ++code) {
      const double p = joint(m, ep, code, T);
      sequence_posterior[code] = p;
      likelihood += p;
      std::size_t c = code;
      for (std::size_t t = T + 1; t-- > 0;) {
        smoothed[t][c % S] += p;
        c /= S;
      }
    }
    for (auto& row : smoothed) {
      for (auto& v : row) v = likelihood > 0 ? v / likelihood : 0.0;
    }
    for (auto& v : sequence_posterior) v = likelihood > 0 ? v / likelihood : 0.0;
  }

  // p(s_0..s_t, o_1..o_t) for the prefix coded base S with s_0 most significant.
  static double joint(const TinyHmm& m, const TinyEpisode& ep, std::size_t code, std::size_t t) {
    const auto S = static_cast<std::size_t>(m.S);
    std::vector<int> s(t + 1);
    for (std::size_t u = t + 1; u-- > 0;) {
      s[u] = static_cast<int>(code % S);
      code /= S;
    }
    double p = ep.initial[static_cast<std::size_t>(s[0])];
    for (std::size_t u = 1; u <= t && p > 0.0; ++u) {
      const int a = ep.actions[u - 1];
      p *= m.transition(a, s[u - 1], s[u]) * m.emission(a, ep.observations[u - 1], s[u]);
    }
    return p;
  }
};

/// 0.5 sum_k |p_k - q_k|.
inline double total_variation(std::span<const double> p, std::span<const double> q) {
  double d = 0.0;
  for (std::size_t k = 0; k < p.size(); ++k) d += std::abs(p[k] - q[k]);
  return 0.5 * d;
}

/// A bound on the total-variation distance between the empirical distribution of M independent
/// draws from p and p itself that fails with probability at most delta:
///   E[TV] <= 0.5 sum_k sqrt(p_k (1 - p_k) / M)            (Jensen, per cell)
///   P(TV > E[TV] + t) <= exp(-2 M t^2)                      (McDiarmid: one draw moves TV by
///                                                            at most 1/M)
/// so TV <= 0.5 sum_k sqrt(p_k (1 - p_k) / M) + sqrt(log(1 / delta) / (2 M)).
inline double tv_bound(std::span<const double> p, double m, double delta = 1e-9) {
  double e = 0.0;
  for (double v : p) e += std::sqrt(v * (1.0 - v) / m);
  return 0.5 * e + std::sqrt(std::log(1.0 / delta) / (2.0 * m));
}

}  // namespace fbrl::testing
