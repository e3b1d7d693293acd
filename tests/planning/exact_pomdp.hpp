// Exact finite-horizon values of a small flat POMDP by enumerating its belief tree: the oracle the
// planning tests compare POMCP and BA-POMCP against.
//
//   V_0(b) = 0,   V_h(b) = max_a Q_h(b, a),
//   Q_h(b, a) = sum_s b(s) sum_s' T(s'|s,a) R(s,a,s')
//             + gamma * sum_o P(o | b, a) V_{h-1}(b'_{a,o})      (no future after a terminal a),
//   b'_{a,o}(s') proportional to O(o|a,s') sum_s T(s'|s,a) b(s).
#pragma once

#include <algorithm>
#include <functional>
#include <limits>
#include <vector>

namespace fbrl::planning::testing {

struct FlatPomdp {
  int num_states = 0;
  int num_actions = 0;
  int num_observations = 0;
  double discount = 1.0;
  std::function<double(int, int, int)> transition;   // T(s' | s, a) as (s, a, s')
  std::function<double(int, int, int)> observation;  // O(o | a, s') as (a, s', o)
  std::function<double(int, int, int)> reward;       // R(s, a, s')
  std::function<bool(int)> terminal_action;          // the episode ends after this action
};

/// Q_h(b, a) for every action (h >= 1).
inline std::vector<double> exact_q(const FlatPomdp& m, const std::vector<double>& b, int h);

/// V_h(b) (0 for h = 0).
inline double exact_value(const FlatPomdp& m, const std::vector<double>& b, int h) {
  if (h <= 0) return 0.0;
  const auto q = exact_q(m, b, h);
  return *std::max_element(q.begin(), q.end());
}

inline std::vector<double> exact_q(const FlatPomdp& m, const std::vector<double>& b, int h) {
  std::vector<double> q(static_cast<std::size_t>(m.num_actions), 0.0);
  for (int a = 0; a < m.num_actions; ++a) {
    double value = 0.0;
    std::vector<double> predicted(static_cast<std::size_t>(m.num_states), 0.0);
    for (int s = 0; s < m.num_states; ++s) {
      for (int s2 = 0; s2 < m.num_states; ++s2) {
        const double p = b[static_cast<std::size_t>(s)] * m.transition(s, a, s2);
        value += p * m.reward(s, a, s2);
        predicted[static_cast<std::size_t>(s2)] += p;
      }
    }
    if (h > 1 && !m.terminal_action(a)) {
      for (int o = 0; o < m.num_observations; ++o) {
        std::vector<double> next(static_cast<std::size_t>(m.num_states), 0.0);
        double po = 0.0;
        for (int s2 = 0; s2 < m.num_states; ++s2) {
          next[static_cast<std::size_t>(s2)] =
              predicted[static_cast<std::size_t>(s2)] * m.observation(a, s2, o);
          po += next[static_cast<std::size_t>(s2)];
        }
        if (po <= 0.0) continue;
        for (double& x : next) x /= po;
        value += m.discount * po * exact_value(m, next, h - 1);
      }
    }
    q[static_cast<std::size_t>(a)] = value;
  }
  return q;
}

/// Bayes' rule for one (a, o) step of belief b.
inline std::vector<double> belief_update(const FlatPomdp& m, const std::vector<double>& b, int a,
                                         int o) {
  std::vector<double> next(static_cast<std::size_t>(m.num_states), 0.0);
  double total = 0.0;
  for (int s2 = 0; s2 < m.num_states; ++s2) {
    double p = 0.0;
    for (int s = 0; s < m.num_states; ++s)
      p += b[static_cast<std::size_t>(s)] * m.transition(s, a, s2);
    next[static_cast<std::size_t>(s2)] = p * m.observation(a, s2, o);
    total += next[static_cast<std::size_t>(s2)];
  }
  for (double& x : next) x /= total;
  return next;
}

}  // namespace fbrl::planning::testing
