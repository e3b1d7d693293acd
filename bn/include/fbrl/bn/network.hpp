// A 2-slice network: a TwoSliceStructure plus one CountTable per output node.
//
// The tables may hold Dirichlet counts or probabilities; every operation reads them through the
// expected CPT (count / row total). A "dynamic Bayes net per action" is, to bn, simply a
// std::vector<Network> indexed by an integer.
#pragma once

#include <span>
#include <vector>

#include "fbrl/bn/random.hpp"
#include "fbrl/bn/structure.hpp"
#include "fbrl/bn/table.hpp"

namespace fbrl::bn {

/// A Bayes net over a two-slice structure: one CountTable per output node, read as Dirichlet
/// counts or as probabilities (its expected CPT is each row divided by its total).
class Network {
 public:
  Network() = default;
  /// One table per output, sized num_parent_configs(j) x cardinality, every cell `fill`.
  explicit Network(TwoSliceStructure structure, double fill = 0.0);

  /// The graph.
  [[nodiscard]] const TwoSliceStructure& structure() const { return structure_; }
  /// The number of output nodes (tables).
  [[nodiscard]] int num_outputs() const { return structure_.num_outputs(); }
  /// The table of output `output` (a row per configuration of its parents).
  [[nodiscard]] const CountTable& table(int output) const { return tables_[output]; }
  /// The table of output `output`, writable (its shape is fixed by the structure).
  [[nodiscard]] CountTable& table(int output) { return tables_[output]; }
  /// Changes the parents of one output and replaces its table by a fresh one filled with `fill`
  /// (InvalidArgument as TwoSliceStructure::set_parents).
  void set_parents(int output, std::vector<int> parents, double fill = 0.0);

  /// Samples every output node in topological order from the expected CPTs. `values` is a full
  /// node assignment (size num_nodes()) whose inputs the caller has filled. No allocation.
  void sample_outputs(std::span<int> values, Rng& rng) const {
    const int num_inputs = structure_.num_inputs();
    for (int j : structure_.topological_order()) {
      values[num_inputs + j] = tables_[j].sample(structure_.parent_config(j, values), rng);
    }
  }
  /// Product over outputs of the expected probability of the output's value in `values`.
  [[nodiscard]] double probability(std::span<const int> values) const;
  /// Sum over outputs of log expected probabilities (-inf when one is 0; never NaN).
  [[nodiscard]] double log_probability(std::span<const int> values) const;
  /// Adds `amount` to the cell (parent config, value) of every output node.
  void add_counts(std::span<const int> values, double amount = 1.0);
  /// Throws InvalidArgument naming the output and configuration of the first row that has a
  /// negative entry or does not sum to 1 within `tol`.
  void validate_probabilities(double tol = 1e-9) const;

  /// The same structure and the same tables, cell by cell.
  friend bool operator==(const Network&, const Network&) = default;

 private:
  TwoSliceStructure structure_;
  std::vector<CountTable> tables_;
};

}  // namespace fbrl::bn
