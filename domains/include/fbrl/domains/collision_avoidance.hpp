// Collision Avoidance (Luo et al. 2016, as adapted by the FBA-POMDP paper).
//
// A W x H grid (H odd). The agent's plane starts at the right edge (x = W-1) in the middle row
// and moves one column left every step; obstacle i lives in column i and moves vertically at
// random. State features: `x` (W), `y` (H), then `obstacle_y<i>` (H) per obstacle. Observation
// features: `obstacle_obs<i>` (H) per obstacle. Actions: 0 down (y-1), 1 stay, 2 up (y+1),
// clamped to the grid.
//
//   x' = max(x - 1, 0), y' = clamp(y + move) (known, deterministic);
//   obstacle: stays with p `obstacle_stay`, moves up or down with (1 - p)/2 each; a move off
//             the grid becomes a stay (top row: stay 0.75, down 0.25 for p = 0.5);
//   observation of obstacle i: clamp(obstacle_y' + round(N(0, sd^2))) to [0, H-1]; the
//             probability of an edge value includes the clamped tail mass;
//   reward: 0 for stay, -1 for up/down; a collision in s' (x' < number of obstacles and y' equal
//           to the obstacle of column x') gives `collision_reward` instead and ends the episode;
//           reaching x' = 0 ends it too;
//   start:  x = W-1, y and every obstacle in row H/2.
//
// The agent's own position is known: it is deterministic from the start and the actions, so the
// belief tracks it exactly through the known x' and y' nodes.
//
// Prior knowledge: everything but the obstacles' transitions is known. The prior believes an
// obstacle stays with `prior_stay` (0.9) and moves either way with (1 - prior_stay)/2, edges as in
// the truth (stay 0.95 at the top and bottom), total count C per row. For a parent set of
// obstacle_y<i>' lacking obstacle_y<i> the counts are uniform C/H (the prior averaged over the
// missing parent). Structure prior: under every action obstacle_y<i>' always has obstacle_y<i>,
// and every other state feature (at t) is a parent with probability 1/2 independently. The MH
// proposal picks an action and toggles one of those candidate edges.
#pragma once

#include <vector>

#include "fbrl/domains/factored_domain.hpp"

namespace fbrl::domains {

namespace collision_avoidance {
inline constexpr int kDown = 0;
inline constexpr int kStay = 1;
inline constexpr int kUp = 2;
}  // namespace collision_avoidance

/// The parameters of make_collision_avoidance (the paper's values by default).
struct CollisionAvoidanceParams {
  /// The grid's width (the plane moves one column left per step).
  int width = 7;
  int height = 7;  ///< odd
  /// The number of obstacles.
  int num_obstacles = 1;
  double obstacle_stay = 0.5;   ///< true P(obstacle stays) away from the edges
  double observation_sd = 1.0;  ///< standard deviation of the obstacle observation noise
  /// The reward of every step.
  double move_reward = -1.0;
  /// The reward of a collision with an obstacle.
  double collision_reward = -1000.0;
  double prior_stay = 0.9;    ///< the prior's P(obstacle stays)
  double prior_total = 10.0;  ///< C
  /// The prior total count of every known row.
  double known_count = 1e4;
  /// The discount factor.
  double discount = 0.95;
  int horizon = 0;  ///< 0: width - 1 (the episode always ends at x = 0)
};

/// P(obstacle_y' = v | obstacle_y = y) for v = 0..height-1 when it stays with `stay` and moves
/// up or down with (1 - stay)/2 each, a move off the grid becoming a stay.
[[nodiscard]] std::vector<double> obstacle_transition_row(int y, int height, double stay);

/// P(observation = v | obstacle_y' = y) for v = 0..height-1: clamp(y + round(Z)), Z ~ N(0, sd^2),
/// with the clamped tails in the edge values (rows sum to 1).
[[nodiscard]] std::vector<double> obstacle_observation_row(int y, int height, double sd = 1.0);

/// Throws InvalidArgument on width < 2, an even or non-positive height, num_obstacles outside
/// [1, width - 1], probabilities outside [0, 1], sd <= 0, non-positive counts.
[[nodiscard]] FactoredDomain make_collision_avoidance(const CollisionAvoidanceParams& params = {});

}  // namespace fbrl::domains
