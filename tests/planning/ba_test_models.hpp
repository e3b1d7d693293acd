// Bayes-adaptive test models: the example Tiger as a tabular BA-POMDP with chosen prior counts.
#pragma once

#include <vector>

#include "fbrl/planning/ba_pomcp.hpp"
#include "fbrl/planning/tiger_example.hpp"

namespace fbrl::planning::testing {

/// Tiger's known reward and terminal functions of (s, a, s').
struct TigerKnown {
  bool episodic = true;
  [[nodiscard]] double reward(int s, int a, int) const noexcept {
    return examples::Tiger::reward(s, a);
  }
  [[nodiscard]] bool terminal(int, int a, int) const noexcept {
    return episodic && a != examples::Tiger::kListen;
  }
};

/// Counts `total` * (true probability) on every row of Tiger (plus `extra` on every cell).
inline TabularCounts tiger_counts(const examples::Tiger& tiger, double total, double extra = 0.0) {
  TabularCounts c(2, 3, 2);
  for (int s = 0; s < 2; ++s) {
    for (int a = 0; a < 3; ++a) {
      std::vector<double> row(2);
      for (int s2 = 0; s2 < 2; ++s2)
        row[s2] = total * examples::Tiger::transition(s, a, s2) + extra;
      c.set_transition_row(s, a, row);
    }
  }
  for (int a = 0; a < 3; ++a) {
    for (int s2 = 0; s2 < 2; ++s2) {
      std::vector<double> row(2);
      for (int o = 0; o < 2; ++o) row[o] = total * tiger.observation(a, s2, o) + extra;
      c.set_observation_row(a, s2, row);
    }
  }
  return c;
}

}  // namespace fbrl::planning::testing
