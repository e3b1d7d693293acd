// The exact posterior over the parent set of one learned observation node whose candidate
// parents are hidden, static, uniformly started state features: a reference for what
// reinvigoration should find on Factored Tiger-like histories.
//
// Setting (checked; anything else is refused with fbrl::InvalidArgument saying what breaks it).
// A learned observation output o of action a (no required parents, never a parent itself) whose
// candidate parents are next-state nodes f'_j of state features f_j, where every such feature
//   * starts uniform and independent of the other features (no parents and no children in the
//     start network),
//   * keeps its value under every action that is followed by another step of a in the same
//     episode (its known next-state CPT is the identity), and
//   * is read by no other CPT, known or learned (no other output has f_j or f'_j among its
//     required or candidate parents; the features' own transitions aside),
// and the spec has no reward/terminal evidence. Then, with theta integrated out, the history
// enters p(G | h) only through the counts c_e[v] of o = v at the a-steps of each episode e, and
//
//     p(parents(o) = S | h)  is proportional to  p(S) M(S),
//     M(S) = sum over x_1..x_E of prod_e 1/C  DM(N(x) | prior(S)),   N(x)[x][v] = sum_{e: x_e = x}
//     c_e[v],
//
// where x_e is the joint value of the features in S in episode e (C values, uniform), DM the
// Dirichlet-multinomial marginal likelihood of o's family (the BD score, with the Gibbs chain's
// zero-count conventions) and p(S) the structure prior's factor of o's family. The other families
// do not depend on S. M(S) is computed by a dynamic program over episodes whose state is the count
// table N over the first C - 1 configurations (the last is implied), holding log-probabilities;
// its size grows with the history and with C, so a limit (ExactPosteriorOptions::max_states)
// refuses what does not fit. Parent sets whose prior tables are equal share one M (the features
// are exchangeable), so Factored Tiger's {f_1} .. {f_7} cost one program.
//
// Cost. For one binary parent and a binary o the state is (N[0][0], N[0][1]): at most
// (listens heard left + 1) x (listens heard right + 1) states, times the number of episodes.
#pragma once

#include <cstddef>
#include <vector>

#include "fbrl/inference/bayes_adaptive.hpp"
#include "fbrl/inference/dbn_hmm.hpp"

namespace fbrl::inference {

/// Limits of exact_parent_posterior.
struct ExactPosteriorOptions {
  /// Enumerate only parent sets of at most this many candidates (-1: every admissible set). The
  /// result then holds p(S | h, |S| <= max_parents) and says it is not complete.
  int max_parents = -1;
  /// Refuse (fbrl::InvalidArgument) when one dynamic program would hold more states than this.
  std::size_t max_states = std::size_t{1} << 21;
};

/// One parent set of the node and its posterior.
struct ParentSetPosterior {
  std::vector<int> parents;  ///< node ids, ascending
  double log_weight = 0.0;   ///< log p(S) + log M(S) (unnormalised)
  double probability = 0.0;  ///< normalised over the enumerated sets
};

/// The exact posterior over one node's parent sets (exact_parent_posterior).
struct ExactParentPosterior {
  /// Every enumerated admissible parent set, most probable first.
  std::vector<ParentSetPosterior> sets;
  /// Whether every parent set the structure prior admits was enumerated.
  bool complete = true;
  /// The posterior probability of the edge parent -> node (sum over the sets holding it).
  [[nodiscard]] double edge_probability(int parent) const;
};

/// p(parents(output) | history) for the learned observation output `output` of `action` (an
/// output index: n + observation feature). See the file comment for the setting; throws
/// fbrl::InvalidArgument naming what does not fit it, or when a program exceeds max_states.
[[nodiscard]] ExactParentPosterior exact_parent_posterior(
    const BayesAdaptiveModel& model, const History& history, int action, int output,
    const ExactPosteriorOptions& options = {});

}  // namespace fbrl::inference
