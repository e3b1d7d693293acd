// SysAdmin (after Guestrin, Koller and Parr's network administrator), made partially observable:
// n machines on a network, each up or down; a machine fails more often when the machines it
// depends on are down. Each step the administrator reboots one machine or does nothing.
//
// State features: `m0`..`m{n-1}` (0 = down, 1 = up). Observation features: `s0`..`s{n-1}`, a noisy
// status signal of each machine (correct with probability `signal_accuracy`, parent: the
// machine's next status). Actions: `reboot-i` for i = 0..n-1, then `nothing` (n + 1 actions).
// Topologies: `ring` (machine i depends on machine i-1 mod n) and `star` (every machine but the
// server, machine 0, depends on the server).
//
//   reboot i: machine i is up next step (probability 1).
//   otherwise, machine i up:   up next step with probability up_stay - up_drop x (fraction of
//                              its neighbours that are down);
//   machine i down:            up next step with probability recover.
//   reward: the number of machines up after the step. No terminal state; all up at the start.
//
// Prior knowledge: the agent knows the observation model and the reboots, and does not know the
// topology. Every non-reboot next-status node is learned: its own previous status is a required
// parent, every other machine a candidate with probability 1/2, at most `max_parents` parents in
// all (the bound applies to each action's network), so the structure prior is uniform over the
// parent sets of at most max_parents - 1 other machines. The prior mean: the machine keeps its
// status with probability prior_stay (whatever the other parents), total count prior_total.
#pragma once

#include <string>

#include "fbrl/domains/factored_domain.hpp"

namespace fbrl::domains {

/// The parameters of make_sysadmin.
struct SysAdminParams {
  /// The number of machines (at most 10).
  int machines = 8;
  std::string topology = "ring";  ///< "ring" or "star"
  double up_stay = 0.95;          ///< P(up' | up, every neighbour up)
  double up_drop = 0.5;           ///< subtracted times the fraction of neighbours down
  double recover = 0.05;          ///< P(up' | down, no reboot)
  double signal_accuracy = 0.9;   ///< P(signal = status')
  int max_parents = 4;            ///< own status + at most 3 other machines
  double prior_stay = 0.8;        ///< the prior's P(status' = status)
  /// The prior total count C of the learned rows.
  double prior_total = 10.0;
  /// The prior total count of every known row.
  double known_count = 1e4;
  /// The discount factor.
  double discount = 0.95;
  /// The preset maximum episode length.
  int horizon = 30;
};

/// The largest n make_sysadmin accepts: the joint observation (2^n values) must have a flat
/// int64 index, which the planner uses. What the reinvigoration can hold depends on its state
/// sampler: the flat one's hidden-state kernels are sparse DBN products with 4^n (1 + n / 2)
/// nonzeros per chain (6.3 million at n = 10, about 180 MB), so it refuses above n = 10
/// (--mcmc-state-sampler flat); blocked and pgas never form the joint state and cost linearly in
/// n per sweep. (The agents draw their graphs per machine from the bounded structure prior, so
/// the draw itself has no limit.) The tabular baseline refuses on its own above a few thousand
/// states.
inline constexpr int kSysAdminMaxMachines = 62;

/// Throws InvalidArgument naming the bad parameter: n outside [2, kSysAdminMaxMachines], an
/// unknown topology, probabilities outside [0, 1], max_parents below 2 (own status + one
/// neighbour) or non-positive counts.
[[nodiscard]] FactoredDomain make_sysadmin(const SysAdminParams& params = {});

}  // namespace fbrl::domains
