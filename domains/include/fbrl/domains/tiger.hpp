// Tiger (Kaelbling, Littman and Cassandra 1998) and Factored Tiger (the FBA-POMDP paper's
// extension with k uninformative binary state features).
//
// State features: `tiger` (0 = behind the left door, 1 = behind the right door), then f1..fk
// (binary, stationary, irrelevant). One observation feature `hear` (0 = hear left, 1 = hear
// right). Actions: 0 open-left, 1 open-right, 2 listen.
//
//   listen: reward -1; every feature stays; hear = tiger with probability `listen_accuracy`.
//   open d: reward +10 when the tiger is behind the other door, -100 when behind d; the
//           observation is uniform; every feature is redrawn uniformly. In the episodic
//           variant (the paper's) opening a door ends the episode; in the continuing variant
//           the redraw is the reset and the episode goes on.
//   start:  every feature uniform.
//
// Prior knowledge: everything but `hear | listen` is known (prior counts `known_count` x the true
// probabilities). For `hear | listen` with parent set P: when the next-state tiger node is in P,
// every parent configuration gets counts C (p0, 1 - p0) on (correct, wrong); otherwise C (0.5,
// 0.5). Structure prior: under listen each of the k+1 next-state features is a parent of `hear`
// with probability 1/2 independently; every other node's parents are fixed to the truth. The MH
// proposal toggles one of those k+1 edges.
#pragma once

#include "fbrl/domains/factored_domain.hpp"

namespace fbrl::domains {

namespace tiger {
inline constexpr int kOpenLeft = 0;
inline constexpr int kOpenRight = 1;
inline constexpr int kListen = 2;
inline constexpr int kLeft = 0;   ///< tiger behind the left door / hear left
inline constexpr int kRight = 1;  ///< tiger behind the right door / hear right
}  // namespace tiger

/// The parameters of make_tiger and make_factored_tiger (the paper's values by default).
struct TigerParams {
  int k = 0;                      ///< uninformative binary features (Factored Tiger: 7)
  bool episodic = true;           ///< opening a door ends the episode (else: uniform reset)
  double listen_accuracy = 0.85;  ///< P(hear = tiger | listen)
  /// The reward of a listen.
  double listen_reward = -1.0;
  double treasure_reward = 10.0;  ///< opening the door without the tiger
  double tiger_reward = -100.0;   ///< opening the tiger's door
  double prior_correct = 0.6;     ///< p0: the prior's P(hear = tiger | listen)
  /// The structure prior's probability of each edge f_i' -> hear under listen, independently
  /// for every feature (the paper: 1/2, so 2^(k+1) equally likely parent sets).
  double edge_probability = 0.5;
  double prior_total = 10.0;  ///< C: total prior count per parent configuration
  double known_count = 1e4;   ///< total prior count of every known row
  /// The discount factor.
  double discount = 0.95;
  int horizon = 30;  ///< preset maximum episode length (not from the paper)
};

/// The reward of `action` when the tiger is at `tiger` (0 left, 1 right).
[[nodiscard]] double tiger_reward(const TigerParams& params, int tiger, int action);

/// Tiger with k = params.k uninformative features (k = 0 is the classic problem). Throws
/// InvalidArgument on k < 0 or k > 24, probabilities outside [0, 1], or non-positive counts.
[[nodiscard]] FactoredDomain make_tiger(const TigerParams& params = {});

/// Factored Tiger: make_tiger with the paper's k = 7 (|S| = 256) by default.
[[nodiscard]] FactoredDomain make_factored_tiger(TigerParams params = {.k = 7});

}  // namespace fbrl::domains
