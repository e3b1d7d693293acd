// Gridworld (the FBA-POMDP paper's navigation task).
//
// An N x N grid; the agent starts at (0, 0) and must reach a goal cell drawn at the start of
// every episode from a fixed list of candidates; a few "trap" cells make moves unlikely to
// succeed. State features: `x` (N), `y` (N), `goal` (number of candidates). Observation
// features: `x_obs` (N), `y_obs` (N), `goal_obs` (candidates; the goal is observed exactly).
// Actions: 0 up (y+1), 1 right (x+1), 2 down (y-1), 3 left (x-1), clamped to the grid.
//
//   move:   succeeds with p `success` (0.95), on a trap cell (the cell of s) with p
//           `trap_success` (0.15); otherwise the agent stays;
//   goal:   stays for the whole episode;
//   observation of x and of y, independently: a displacement d with P(0) = 0.8,
//           P(i) = 0.2 * 0.5^i for i = 1..N-2 and P(N-1) = P(N-2), a direction +/- with 1/2
//           each, then clamped to the grid (edge cells collect the clamped mass);
//   reward: +1 when the agent is on the goal in s, which also ends the episode (so it takes one
//           more action after arriving); otherwise 0;
//   start:  (0, 0), goal uniform over the candidates.
//
// Goal candidates (edge = N-1; first = N-2 if N < 5, N-3 if N < 7, else N-4): for i in
// [first, N-2] the cells (i, edge) and (edge, i), then (edge, edge), then (edge-1, edge-1) if
// N > 3, then (edge-2, edge-1) and (edge-1, edge-2) if N > 6. Traps: N = 3: {(1,1)};
// 4 <= N < 7: {(edge-1, edge-2), (edge-2, edge-1)}; N >= 7: {(1,1), (edge-1, edge-3),
// (edge-3, edge-1), (edge-2, edge-2)}.
//
// True structure: x' and y' have parents {x, y} under every action (the traps make each depend
// on both); goal' | goal is the identity; x_obs | x', y_obs | y', goal_obs | goal'.
// Prior knowledge: the observation and goal models are known. x' and y' are learned; the prior
// believes every move succeeds with `prior_success` (0.95) on every cell (it does not know the
// traps), total count C per row. Structure prior: x' and y' always have {x, y}; under each action
// each of them also has `goal` as a parent with probability 1/2. The MH proposal picks an action
// and x' or y' and toggles its goal edge.
#pragma once

#include <vector>

#include "fbrl/domains/factored_domain.hpp"

namespace fbrl::domains {

namespace gridworld {
inline constexpr int kUp = 0;
inline constexpr int kRight = 1;
inline constexpr int kDown = 2;
inline constexpr int kLeft = 3;
}  // namespace gridworld

/// A grid cell.
struct Cell {
  /// The column, from 0.
  int x = 0;
  /// The row, from 0.
  int y = 0;
  /// Same column and row.
  friend bool operator==(const Cell&, const Cell&) = default;
};

/// The parameters of make_gridworld (the paper's values by default).
struct GridworldParams {
  int size = 5;                ///< N >= 3
  double success = 0.95;       ///< P(move succeeds) off the traps
  double trap_success = 0.15;  ///< P(move succeeds) on a trap cell
  /// The reward of reaching the goal.
  double goal_reward = 1.0;
  double prior_success = 0.95;  ///< the prior's P(move succeeds), on every cell
  double prior_total = 10.0;    ///< C
  /// The prior total count of every known row.
  double known_count = 1e4;
  /// The discount factor.
  double discount = 0.95;
  int horizon = 30;  ///< preset maximum episode length (not from the paper)
};

/// The goal candidates of an N x N grid in feature order (N >= 3; InvalidArgument otherwise).
[[nodiscard]] std::vector<Cell> gridworld_goals(int size);
/// The trap cells of an N x N grid (N >= 3).
[[nodiscard]] std::vector<Cell> gridworld_traps(int size);
/// P(observed coordinate = v | true coordinate = pos), v = 0..N-1.
[[nodiscard]] std::vector<double> gridworld_observation_row(int pos, int size);

/// Throws InvalidArgument on size < 3 (or too large to encode), probabilities outside [0, 1],
/// non-positive counts or horizon.
[[nodiscard]] FactoredDomain make_gridworld(const GridworldParams& params = {});

}  // namespace fbrl::domains
