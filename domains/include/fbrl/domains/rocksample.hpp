// RockSample(n, k) (after Smith and Simmons, 2004) as a factored POMDP whose rock sensor the agent
// has to learn.
//
// A robot moves on an n x n grid holding k rocks, each good or bad. It can sample the rock under
// it (+10 for a good rock, which then becomes bad; -10 for a bad one; 0 where there is no rock),
// check any rock from afar with a noisy long-range sensor, and leave the grid by its east edge
// (+10, the episode ends). Moving into the other walls does nothing.
//
// State features: `x`, `y` (0..n-1; north is y + 1, east x + 1), `rock0`..`rock{k-1}` (0 = bad,
// 1 = good), and `distance` (0..D-1): the distance from the robot to the rock the last action
// checked, discretised into D equal-width buckets over [0, (n - 1) sqrt 2] (bucket of d:
// min(D - 1, floor(d D / dmax))). `distance` is a deterministic function of the position under
// check-i (0 under every other action) and is never a parent at time t; it exists so that the
// sensor's CPT can have "the distance to the checked rock" as a parent, as a node of the network.
// Observation feature: `sensor` (none, good, bad).
// Actions: north, south, east, west, sample, check-0 .. check-{k-1} (5 + k).
//
//   check-i: sensor' reads rock i's value correctly with probability (1 + eta) / 2, where
//            eta = 2^(-d / d0) is the sensor's efficiency at distance d (d0: the half-efficiency
//            distance, 20 in the classic problem) evaluated at the midpoint of distance' bucket;
//            parents of sensor': distance' and rock_i'.
//   every other action: sensor' = none.
//   sample: rock_i' = bad when the robot stands on rock i (parents x, y, rock_i); else unchanged.
//
// The start: x = 0, y = n / 2 (integer division), every rock good or bad with probability 1/2.
// Rock positions: for (7, 8) the layout of the classic benchmark (also the RockSample_7_8 file of
// the APPL distribution); otherwise k distinct cells drawn uniformly from `layout_seed`.
//
// Leaf value (the `value` rollout policy): the optimal discounted return of the FULLY OBSERVED
// problem from the state (the rocks' values known, the depth limit ignored): an upper bound on
// the value of any belief concentrated on that state. A table of n^2 2^k values, computed when
// the domain is built; only where it holds at most 2^22 values (the domain has no leaf value
// beyond).
//
// Prior knowledge: the agent knows the map, the moves, sampling and the rewards; it does not know
// the sensor. Under check-i, sensor' is learned: rock_i' is a required parent, distance' a
// candidate with probability 1/2 (so fba-pomcp also learns whether the distance matters), and the
// prior mean says the sensor reads correctly with probability `prior_accuracy` at every distance
// (default 0.75: better than chance, far below the truth), with `prior_total` counts per row
// (default 10: a handful of informative checks move it). The agent only learns the sensor from
// evidence about the rocks' values: repeated checks that agree, and (with condition_on_reward)
// the +10 / -10 of sampling.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "fbrl/domains/factored_domain.hpp"

namespace fbrl::domains {

/// The parameters of make_rocksample (RockSample(7, 8) by default).
struct RockSampleParams {
  int size = 7;   ///< n
  int rocks = 8;  ///< k
  /// The distance at which the sensor's efficiency has halved (it is 2^(-distance / this)).
  double half_efficiency_distance = 20.0;
  int distance_buckets = 4;  ///< D
  /// The prior's accuracy of the sensor.
  double prior_accuracy = 0.75;
  /// The prior total count C of the learned rows.
  double prior_total = 10.0;
  /// The prior total count of every known row.
  double known_count = 1e4;
  /// The discount factor.
  double discount = 0.95;
  /// The preset maximum episode length.
  int horizon = 50;
  std::uint64_t layout_seed = 0;  ///< rock positions when (n, k) is not (7, 8)
};

/// The (x, y) cells of the rocks of RockSample(n, k) (see the file comment).
[[nodiscard]] std::vector<std::pair<int, int>> rocksample_layout(int size, int rocks,
                                                                 std::uint64_t layout_seed);

/// The bucket of Euclidean distance `d` among `buckets` equal-width ones over [0, (size-1) sqrt 2].
[[nodiscard]] int rocksample_distance_bucket(double d, int size, int buckets);

/// P(the sensor reads correctly) in `bucket` (the efficiency at the bucket's midpoint distance).
[[nodiscard]] double rocksample_accuracy(int bucket, int size, int buckets, double half_distance);

/// Throws InvalidArgument naming the bad parameter: size < 2 or > 30, rocks outside
/// [1, min(size^2, 16)], distance_buckets outside [1, 16], a non-positive half-efficiency
/// distance, prior_accuracy outside [0, 1], non-positive counts, horizon < 1.
[[nodiscard]] FactoredDomain make_rocksample(const RockSampleParams& params = {});

}  // namespace fbrl::domains
