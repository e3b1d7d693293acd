// Order MCMC (Friedman and Koller, 2003): Metropolis-Hastings over node orders.
//
// Fix a maximum in-degree k. Given a total order < of the output nodes, a DAG is *compatible*
// with < when every output's parents are inputs or outputs before it, at most k of them. Under an
// order-modular prior (orders uniform, then each compatible DAG weighted by the structure prior's
// per-family factors rho_c(U)),
//
//   P(D, <) ∝ prod_c  sum_{U compatible with < at c}  exp(score(c, U)) rho_c(U),
//
// so the posterior over orders factorises over nodes, and given an order the parent sets of the
// nodes are independent, each drawn with probability ∝ exp(score(c, U)) rho_c(U). OrderScores
// precomputes log(exp(score(c, U)) rho_c(U)) for every output c and every parent set U of at most
// k nodes (sum_{s <= k} C(n - 1, s) sets per output), indexed by the combinatorial number system,
// and sums over the subsets of an output's predecessors without scanning incompatible sets.
// rho_c(U) is the StructurePrior's modular prior: prod over candidate edges of p or (1 - p), 0
// when U lacks a required edge or holds a forbidden one.
//
// The sampler proposes swapping the nodes at two uniformly drawn positions (symmetric), which
// changes the compatible sets only of the nodes between the two positions, and accepts with
// probability min(1, P(D, <') / P(D, <)). Each recorded order contributes the exact edge
// posteriors given that order (a Rao-Blackwellised estimate of P(u -> c | D)), and the best DAG
// compatible with it (each node's best compatible parent set).
//
// The prior this implies over DAGs is P(G) ∝ (number of orders compatible with G) prod_c rho_c,
// NOT the structure prior alone: a DAG with many linear extensions (the empty graph has n! of
// them, a chain one) gets proportionally more prior mass. The estimates are exact for that prior
// as the chain grows; they differ from run_structure_mcmc's, whose prior is the structure prior
// itself (uniform over DAGs with p = 1/2).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "fbrl/bn/random.hpp"
#include "fbrl/bn/score.hpp"
#include "fbrl/bn/structure.hpp"
#include "fbrl/bn/structure_mcmc.hpp"
#include "fbrl/bn/structure_prior.hpp"

namespace fbrl::bn {

/// The precomputed family terms of order MCMC. Read-only after construction (thread-safe to
/// share between chains).
class OrderScores {
 public:
  /// Scores every parent set of at most min(max_parents, prior.max_in_degree(), n - 1) nodes of
  /// every output; sets above an output's own bound prior.max_in_degree(c) get score -inf
  /// (InvalidArgument when max_parents < 0, the prior's nodes differ from the score's, or the
  /// tables would exceed `max_entries` entries).
  OrderScores(BDScore& score, const StructurePrior& prior, int max_parents,
              std::size_t max_entries = std::size_t{1} << 26);

  /// The number of input nodes (fixed parents, never children).
  [[nodiscard]] int num_inputs() const { return num_inputs_; }
  /// The number of output nodes (the ones ordered).
  [[nodiscard]] int num_outputs() const { return num_outputs_; }
  /// Inputs plus outputs.
  [[nodiscard]] int num_nodes() const { return num_inputs_ + num_outputs_; }
  /// The largest parent set scored (the constructor's bound, clipped to n - 1 and the prior's).
  [[nodiscard]] int max_parents() const { return k_; }
  /// Parent sets scored per output.
  [[nodiscard]] std::size_t sets_per_output() const { return per_output_; }
  /// The cardinalities of every node, by node id.
  [[nodiscard]] std::span<const int> cardinalities() const { return cards_; }

  /// log P(D, <) up to a constant: the sum of node_log_sum over outputs. `order` lists the output
  /// indices, earliest first (InvalidArgument unless it is a permutation of 0..O-1).
  [[nodiscard]] double log_order_score(std::span<const int> order) const;
  /// log sum over parent sets U of output c within `predecessors` (sorted node ids, each an
  /// input or another output) of exp(score(c, U)) rho_c(U); -inf when every one is ruled out.
  [[nodiscard]] double node_log_sum(int c, std::span<const int> predecessors) const;
  /// Edge posteriors given the order: [parent node * num_outputs() + child output].
  [[nodiscard]] std::vector<double> edge_posterior(std::span<const int> order) const;
  /// One DAG drawn from the posterior given the order (parent sets drawn independently).
  [[nodiscard]] TwoSliceStructure sample_dag(std::span<const int> order, Rng& rng) const;
  /// The DAG of highest score + log prior compatible with the order.
  [[nodiscard]] TwoSliceStructure best_dag(std::span<const int> order) const;

  /// What one pass over a node's compatible sets yields.
  struct NodeSummary {
    double log_sum = 0.0;           ///< as node_log_sum
    double best = 0.0;              ///< highest log term (score + log prior) of a set
    std::vector<int> best_parents;  ///< that set (sorted node ids)
    std::vector<double> edge;       ///< [parent node]: P(parent -> c | order)
    /// Scratch storage of summarise (no meaning to callers).
    std::vector<int> local, stack;  ///< scratch
  };
  /// Fills `out` for output c (allocation-free once `out` has been used).
  void summarise(int c, std::span<const int> predecessors, NodeSummary& out) const;
  /// The sorted predecessor node ids of output c when `position[j]` is the place of output j in
  /// the order (inputs always precede). Writes into `out`.
  void predecessors(int c, std::span<const int> position, std::vector<int>& out) const;

 private:
  friend class OrderSampler;
  // Calls f(index into the node's table) for every subset of at most k elements of the sorted
  // local indices `local`; the members of the current subset are stack[0..size), largest first.
  template <class F>
  void for_each_subset(std::span<const int> local, std::vector<int>& stack, F&& f) const;
  template <class F>
  void subsets_of_size(std::span<const int> local, std::vector<int>& stack, int size, int j,
                       std::size_t limit, std::size_t rank, F& f) const;
  void to_local(int c, std::span<const int> predecessors, std::vector<int>& out) const;
  [[nodiscard]] double log_sum_local(int c, std::span<const int> local,
                                     std::vector<int>& stack) const;
  [[nodiscard]] std::size_t binom(int a, int b) const {
    return binom_[static_cast<std::size_t>(a) * static_cast<std::size_t>(k_ + 1) +
                  static_cast<std::size_t>(b)];
  }
  [[nodiscard]] std::vector<int> checked_positions(std::span<const int> order) const;

  int num_inputs_ = 0;
  int num_outputs_ = 0;
  int k_ = 0;
  std::vector<int> cards_;
  std::size_t per_output_ = 0;
  std::vector<std::size_t> offset_;  // offset_[s]: first index of the s-subsets
  std::vector<std::size_t> binom_;   // binom_[a * (k + 1) + b] = C(a, b)
  std::vector<double> log_term_;     // [output * per_output_ + index]
  std::vector<double> weight_;       // exp(log_term_ - node_max_)
  std::vector<double> node_max_;     // per output
};

/// Settings of order_mcmc: the chain over orders and what it records.
struct OrderMcmcOptions {
  int max_parents = 3;              ///< the in-degree bound k of the order-modular prior
  std::int64_t iterations = 10000;  ///< recorded-phase iterations (after burn-in)
  /// Iterations discarded first.
  std::int64_t burn_in = 1000;
  /// Record every thin-th order (>= 1).
  std::int64_t thin = 1;
  /// The first order (output indices, earliest first); default a topological order of the
  /// required edges (by index among ties).
  std::optional<std::vector<int>> start_order;
};

/// What order_mcmc recorded: edge posteriors, the best DAG and the chain's acceptance.
struct OrderMcmcResult {
  /// Mean over recorded orders of P(parent -> child | order, D): [parent * num_outputs + child].
  std::vector<double> edge_probability;
  /// The number of outputs (the stride of edge_probability).
  int num_outputs = 0;
  TwoSliceStructure best;           ///< best DAG compatible with a recorded order
  double best_log_posterior = 0.0;  ///< its score + log structure prior
  /// The chain's final order.
  std::vector<int> last_order;
  /// log_order_score of the final order.
  double last_log_order_score = 0.0;
  /// Swap proposals made (burn-in included).
  std::int64_t proposed = 0;
  /// Swap proposals accepted.
  std::int64_t accepted = 0;
  /// Orders recorded.
  std::int64_t samples = 0;
  /// P(parent -> output child), averaged over the recorded orders.
  [[nodiscard]] double edge(int parent, int child) const {
    return edge_probability[static_cast<std::size_t>(parent) * num_outputs + child];
  }
  /// accepted / proposed (0 when nothing was proposed).
  [[nodiscard]] double acceptance_rate() const {
    return proposed == 0 ? 0.0 : static_cast<double>(accepted) / static_cast<double>(proposed);
  }
};

/// The state of one order chain. Allocation-free per step once constructed.
class OrderSampler {
 public:
  /// InvalidArgument unless `order` is a permutation of the outputs.
  OrderSampler(const OrderScores& scores, std::vector<int> order);
  /// The current order: output indices, earliest first.
  [[nodiscard]] std::span<const int> order() const { return order_; }
  /// log_order_score of the current order.
  [[nodiscard]] double log_score() const { return log_score_; }
  /// One swap proposal and MH accept step. Returns whether it was accepted.
  bool step(Rng& rng);
  /// The order positions [first, last] the last accepted swap changed (their nodes' compatible
  /// sets changed; nobody else's did).
  [[nodiscard]] int changed_first() const { return first_; }
  /// The last position changed by the last accepted swap (see changed_first).
  [[nodiscard]] int changed_last() const { return last_; }

 private:
  const OrderScores* scores_;
  std::vector<int> order_, position_;
  std::vector<double> node_log_;
  std::vector<double> proposed_log_;
  std::vector<int> preds_, local_, stack_;
  double log_score_ = 0.0;
  int first_ = 0, last_ = -1;
};

/// Runs order MCMC from options.start_order. The prior must admit at least one DAG compatible
/// with the starting order (InvalidArgument otherwise, e.g. when required edges form a cycle).
[[nodiscard]] OrderMcmcResult run_order_mcmc(BDScore& score, const StructurePrior& prior,
                                             const OrderMcmcOptions& options, Rng& rng);

/// The same with precomputed tables (so several chains can share them).
[[nodiscard]] OrderMcmcResult run_order_mcmc(const OrderScores& scores,
                                             const OrderMcmcOptions& options, Rng& rng);

/// An order MCMC result in the edge sampler's result type (edge posteriors, the best DAG and its
/// log posterior, proposals, acceptances, samples), so one report serves both samplers. The
/// order sampler has no final DAG: `last` is left empty.
[[nodiscard]] StructureMcmcResult as_structure_mcmc_result(const OrderMcmcResult& r);

}  // namespace fbrl::bn
