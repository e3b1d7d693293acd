// The graph of a 2-slice (dynamic) Bayes net; with no input nodes it is a plain static Bayes net.
//
// Nodes are numbered 0..I-1 for the I input nodes (slice t, never given parents) and I..I+O-1 for
// the O output nodes (slice t+1). An "output index" j in 0..O-1 names output node I+j. Every
// output node has a sorted, duplicate-free parent set of node ids (inputs or other outputs); the
// graph is kept acyclic. Edits (set_parents) recompute the topological order with Boost.Graph and
// the flat per-output arrays (parents, strides, configuration counts) the hot path reads.
#pragma once

#include <span>
#include <vector>

namespace fbrl::bn {

/// A two-slice DAG: input nodes (without parents) and output nodes, each output with a sorted
/// list of parents among the inputs and the other outputs, kept acyclic, with each node's
/// cardinality and the parent-configuration strides of each output.
class TwoSliceStructure {
 public:
  TwoSliceStructure() = default;
  /// A structure without edges. Every cardinality must be >= 1 (InvalidArgument otherwise).
  TwoSliceStructure(std::vector<int> input_cardinalities, std::vector<int> output_cardinalities);

  /// The number of input nodes (node ids 0..num_inputs-1).
  [[nodiscard]] int num_inputs() const { return num_inputs_; }
  /// The number of output nodes (node ids num_inputs..num_nodes-1).
  [[nodiscard]] int num_outputs() const { return num_outputs_; }
  /// Inputs plus outputs.
  [[nodiscard]] int num_nodes() const { return num_inputs_ + num_outputs_; }
  /// The node id of output index j (num_inputs() + j).
  [[nodiscard]] int output_node(int output) const { return num_inputs_ + output; }
  /// True for node ids 0..num_inputs()-1.
  [[nodiscard]] bool is_input(int node) const { return node < num_inputs_; }
  /// The number of values of node `node`.
  [[nodiscard]] int cardinality(int node) const { return cards_[node]; }
  /// Cardinalities of all nodes, inputs first.
  [[nodiscard]] std::span<const int> cardinalities() const { return cards_; }

  /// The parents of output index `output`, sorted node ids.
  [[nodiscard]] std::span<const int> parents(int output) const {
    return {flat_parents_.data() + begin_[output], flat_parents_.data() + begin_[output + 1]};
  }
  /// Replaces the parents of `output`: sorts and dedups; throws InvalidArgument (leaving the
  /// structure unchanged) on an id outside 0..num_nodes()-1, a self-loop, a cycle, or a parent
  /// configuration count that does not fit in int.
  void set_parents(int output, std::vector<int> parents);
  /// Is parent_node a parent of output index `output`?
  [[nodiscard]] bool has_edge(int parent_node, int output) const;
  /// Would adding parent_node -> output close a directed cycle (or be a self-loop)? Inputs never
  /// create cycles. An edge already present reports false.
  [[nodiscard]] bool creates_cycle(int parent_node, int output) const;
  /// Output indices in an order where every output comes after its output parents.
  [[nodiscard]] std::span<const int> topological_order() const { return topo_; }
  /// Product of the parent cardinalities (1 without parents).
  [[nodiscard]] int num_parent_configs(int output) const { return num_configs_[output]; }
  /// Mixed-radix strides of the parents: config = sum_k values[parents[k]] * strides[k]; the
  /// first (smallest id) parent is the most significant digit.
  [[nodiscard]] std::span<const int> parent_strides(int output) const {
    return {flat_strides_.data() + begin_[output], flat_strides_.data() + begin_[output + 1]};
  }
  /// The parent configuration of `output` in a full node assignment (size num_nodes()).
  [[nodiscard]] int parent_config(int output, std::span<const int> values) const {
    const int* p = flat_parents_.data() + begin_[output];
    const int* s = flat_strides_.data() + begin_[output];
    const int* e = flat_parents_.data() + begin_[output + 1];
    int config = 0;
    for (; p != e; ++p, ++s) config += values[*p] * *s;
    return config;
  }
  /// Total number of edges.
  [[nodiscard]] int num_edges() const { return static_cast<int>(flat_parents_.size()); }

  /// Same nodes, cardinalities and parent sets.
  friend bool operator==(const TwoSliceStructure& a, const TwoSliceStructure& b) {
    return a.num_inputs_ == b.num_inputs_ && a.cards_ == b.cards_ && a.begin_ == b.begin_ &&
           a.flat_parents_ == b.flat_parents_;
  }

 private:
  void rebuild(std::vector<std::vector<int>> parents);  // validates, then commits
  [[nodiscard]] std::vector<std::vector<int>> parent_lists() const;

  int num_inputs_ = 0;
  int num_outputs_ = 0;
  std::vector<int> cards_;
  std::vector<int> begin_{0};  // parents of output j are flat_parents_[begin_[j], begin_[j+1])
  std::vector<int> flat_parents_;
  std::vector<int> flat_strides_;
  std::vector<int> num_configs_;
  std::vector<int> topo_;
};

}  // namespace fbrl::bn
