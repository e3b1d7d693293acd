// The HMM of a 2-slice Bayes net: SparseKernel transitions and emission rows read from a
// fbrl::bn::Network, without any |S| x |S| table.
//
// Layout of the network (the paper's form, generalised to intra-slice edges):
//   inputs  0..F-1     the state features at t (cardinalities c_0..c_{F-1});
//   outputs 0..F-1     the same features at t+1 (same cardinalities);
//   outputs F..O-1     observation features (at t+1).
// Next-state outputs may have parents among the inputs and among the next-state outputs (the
// graph is acyclic); observation outputs among the next-state and the other observation outputs.
// An observation output with an input parent makes the evidence depend on (s, s'), which an
// emission row cannot express: build_kernel/fill_emission throw fbrl::InvalidArgument then (fold
// the observation into a kernel per (action, observation) instead).
//
// Probabilities are the network's expected CPTs (count / row total; a row of total 0 is
// uniform), so the same code serves counts, expected models and sampled CPTs (a table of
// probabilities). The successors of s are enumerated as the product of each next-state node's
// nonzero support (FactoredSuccessorEnumerator), in the network's topological order.
#pragma once

#include <span>
#include <vector>

#include "fbrl/bn/network.hpp"
#include "fbrl/inference/forward_backward.hpp"

namespace fbrl::inference {

/// Workspace that turns networks over a fixed factored state space into kernels and emissions.
/// Allocation-free after the first call for a given network shape. Not thread-safe.
class NetworkHmmBuilder {
 public:
  NetworkHmmBuilder() = default;
  /// The state space: feature cardinalities, feature 0 most significant. Throws
  /// fbrl::InvalidArgument for bad cardinalities or more than 2^31 - 1 states.
  explicit NetworkHmmBuilder(std::span<const int> state_cardinalities);

  /// The number of joint states.
  [[nodiscard]] std::int32_t num_states() const noexcept { return enumerator_.num_states(); }
  /// The number of state features.
  [[nodiscard]] int num_features() const noexcept { return enumerator_.num_features(); }

  /// kernel(s, s') = prod over next-state outputs of the expected CPT entry. With `rows` (one
  /// flag per state) only the flagged states get their successors; the other rows stay empty.
  /// Throws fbrl::InvalidArgument when the network does not have the layout above.
  void build_kernel(const fbrl::bn::Network& network, SparseKernel& kernel,
                    std::span<const char> rows = {});

  /// The successors of one state under a 2-slice structure of the layout above whose CPTs come
  /// from the caller: `table(output, config)` returns the table of next-state output `output`
  /// (read through its expected row `config`, as build_kernel reads a network's), and
  /// emit(next_state, probability) is called for every successor of positive probability, in
  /// the structure's topological order. `state` holds the feature values. This is
  /// build_kernel's enumeration for one row; the callback lets a caller fill a row on demand
  /// before it is read. Allocation-free while the topological order stays the same.
  template <class Table, class Emit>
  void enumerate_successors(const fbrl::bn::TwoSliceStructure& structure,
                            std::span<const int> state, Table&& table, Emit&& emit) {
    prepare_order(structure);
    const int f = num_features();
    for (int i = 0; i < f; ++i) values_[i] = state[i];
    enumerator_.enumerate(
        [&](int output, std::span<const int> next) {
          for (int i = 0; i < f; ++i) values_[f + i] = next[i];
          const int config = structure.parent_config(output, values_);
          return expected_row(table(output, config), output, config);
        },
        emit);
  }

  /// out[s'] = prod over observation outputs of the expected probability of `observation`
  /// (values of outputs F..O-1) given s'. out has num_states() entries.
  void fill_emission(const fbrl::bn::Network& network, std::span<const int> observation,
                     std::span<double> out);

 private:
  void check_layout(const fbrl::bn::Network& network, bool need_observations) const;
  void prepare_order(const fbrl::bn::TwoSliceStructure& structure);
  // Row `config` of `table` as probabilities (count / total; uniform when the total is 0), in
  // output `output`'s scratch row.
  std::span<const double> expected_row(const fbrl::bn::CountTable& table, int output, int config) {
    const double total = table.total(config);
    const auto row = table.row(config);
    double* buf = scratch_.data() + scratch_offset_[output];
    const int card = cards_[output];
    if (total > 0.0) {
      const double inv = 1.0 / total;
      for (int v = 0; v < card; ++v) buf[v] = row[v] * inv;
    } else {
      for (int v = 0; v < card; ++v) buf[v] = 1.0 / card;
    }
    return {buf, static_cast<std::size_t>(card)};
  }

  std::vector<int> cards_;
  FactoredSuccessorEnumerator enumerator_;
  std::vector<int> order_;       // next-state outputs in topological order
  std::vector<int> values_;      // a full node assignment of the network
  std::vector<int> current_;     // decoded current state
  std::vector<double> scratch_;  // one expected-CPT row per state feature
  std::vector<std::size_t> scratch_offset_;
};

}  // namespace fbrl::inference
