// Priors over structures and the single-edge proposals of structure MCMC.
//
// StructurePrior: every possible edge parent -> output has an inclusion probability p. p == 1
// makes the edge required, p == 0 forbids it, 0 < p < 1 makes it a *candidate* that proposals may
// toggle. Edges are independent a priori, subject to acyclicity and a maximum in-degree per
// output (one bound for every output, or one per output), so
//
//   log P(G) = sum over candidates of (edge in G ? log p : log(1 - p))   (+ const)
//
// when G holds every required edge, no forbidden edge and no node above the in-degree bound;
// otherwise log P(G) = -inf. With p = 1/2 everywhere this is uniform over the admitted DAGs.
//
// Proposals (each returns the edit, its legality and log q(G | G') - log q(G' | G)):
//   toggle   pick one of the C candidate edges uniformly; remove it if present, else add it.
//            Symmetric: the reverse move picks the same edge with the same 1/C, log ratio 0.
//   reverse  pick one of the R(G) reversible edges uniformly (u -> v with both u -> v and v -> u
//            candidates, u and v outputs) and reverse it. The reverse move picks v -> u among
//            R(G') edges, so the log ratio is log R(G) - log R(G').
// An illegal proposal (a cycle, an in-degree above the bound, nothing to reverse) has target
// probability zero; Metropolis-Hastings simply rejects it, which keeps the chain correct.
#pragma once

#include <limits>
#include <span>
#include <vector>

#include "fbrl/bn/edit.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/bn/structure.hpp"

namespace fbrl::bn {

/// An edge parent (node id) -> child (output index).
struct Edge {
  /// The parent's node id.
  int parent = 0;
  /// The child's output index.
  int child = 0;
  /// Same parent and same child.
  friend bool operator==(const Edge&, const Edge&) = default;
};

/// A prior over two-slice structures: an independent probability for every edge, required (1)
/// and forbidden (0) edges, and optional bounds on the number of parents.
class StructurePrior {
 public:
  StructurePrior() = default;
  /// Every edge input -> output gets `edge_probability`; output -> output edges get it too when
  /// `allow_intra_slice`, and probability 0 otherwise. Self-loops are impossible.
  StructurePrior(int num_inputs, int num_outputs, double edge_probability = 0.5,
                 bool allow_intra_slice = true);

  /// The number of input nodes.
  [[nodiscard]] int num_inputs() const { return num_inputs_; }
  /// The number of output nodes.
  [[nodiscard]] int num_outputs() const { return num_outputs_; }
  /// Inputs plus outputs.
  [[nodiscard]] int num_nodes() const { return num_inputs_ + num_outputs_; }

  /// The prior probability of the edge parent -> output child.
  [[nodiscard]] double edge_probability(int parent, int child) const {
    return prob_[static_cast<std::size_t>(parent) * num_outputs_ + child];
  }
  /// p in [0, 1]; InvalidArgument on a bad id, a self-loop with p > 0, or p outside [0, 1].
  void set_edge_probability(int parent, int child, double p);
  /// Makes parent -> output child required (probability 1).
  void require_edge(int parent, int child) { set_edge_probability(parent, child, 1.0); }
  /// Forbids parent -> output child (probability 0).
  void forbid_edge(int parent, int child) { set_edge_probability(parent, child, 0.0); }
  /// Maximum number of parents of every output (k >= 0); default unbounded.
  void set_max_in_degree(int k);
  /// Maximum number of parents of output `child` only (k >= 0); InvalidArgument on a bad id.
  void set_max_in_degree(int child, int k);
  /// The bound of output `child` (INT_MAX when unbounded).
  [[nodiscard]] int max_in_degree(int child) const {
    return max_in_[static_cast<std::size_t>(child)];
  }
  /// The largest bound of any output (INT_MAX when one is unbounded; 0 without outputs).
  [[nodiscard]] int max_in_degree() const;

  /// Whether parent -> output child is a candidate: allowed, and not required.
  [[nodiscard]] bool is_candidate(int parent, int child) const {
    const double p = edge_probability(parent, child);
    return p > 0.0 && p < 1.0;
  }
  /// The candidate edges, ordered by (child, parent).
  [[nodiscard]] std::span<const Edge> candidates() const { return candidates_; }
  /// The required edges, ordered by (child, parent).
  [[nodiscard]] std::span<const Edge> required() const { return required_; }

  /// Does `s` hold every required edge, no forbidden edge, and respect the in-degree bound?
  /// InvalidArgument when its node counts differ from the prior's.
  [[nodiscard]] bool admits(const TwoSliceStructure& s) const;
  /// log P(s) up to a constant; -inf when not admitted.
  [[nodiscard]] double log_prior(const TwoSliceStructure& s) const;
  /// log P(s after e) - log P(s), assuming s is admitted; -inf when the result is not.
  [[nodiscard]] double log_prior_delta(const TwoSliceStructure& s, const EdgeEdit& e) const;
  /// Adds every required edge to `s` (InvalidArgument if that makes a cycle).
  void add_required_edges(TwoSliceStructure& s) const;

 private:
  void check_shape(const TwoSliceStructure& s) const;
  void rebuild_lists();
  [[nodiscard]] double edge_term(int parent, int child, bool present) const;

  int num_inputs_ = 0;
  int num_outputs_ = 0;
  std::vector<int> max_in_;   // per output
  std::vector<double> prob_;  // [parent node][child output]
  std::vector<Edge> candidates_;
  std::vector<Edge> required_;
};

/// A proposed edit with its legality and log proposal ratio log q(G | G') - log q(G' | G).
struct Proposal {
  /// The proposed edit (meaningless when not legal).
  EdgeEdit edit;
  /// Whether a move was found (false: nothing to propose, the state is kept).
  bool legal = false;
  /// log q(reverse move) - log q(move), for the Metropolis-Hastings ratio.
  double log_proposal_ratio = 0.0;
};

/// The toggle proposal of candidate number `index` (0 <= index < candidates().size()).
[[nodiscard]] Proposal toggle_proposal(const TwoSliceStructure& s, const StructurePrior& prior,
                                       int index);
/// A toggle proposal with a uniformly drawn candidate (illegal when there is none).
[[nodiscard]] Proposal propose_toggle(const TwoSliceStructure& s, const StructurePrior& prior,
                                      Rng& rng);
/// The edges of `s` that a reverse proposal may pick: u -> v with u, v outputs and both
/// u -> v and v -> u candidates. Ordered by (child, parent).
[[nodiscard]] std::vector<Edge> reversible_edges(const TwoSliceStructure& s,
                                                 const StructurePrior& prior);
/// The reverse proposal of reversible edge number `index`.
[[nodiscard]] Proposal reverse_proposal(const TwoSliceStructure& s, const StructurePrior& prior,
                                        int index);
/// A reverse proposal with a uniformly drawn reversible edge (illegal when there is none).
[[nodiscard]] Proposal propose_reverse(const TwoSliceStructure& s, const StructurePrior& prior,
                                       Rng& rng);

}  // namespace fbrl::bn
