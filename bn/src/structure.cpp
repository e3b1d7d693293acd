#include "fbrl/bn/structure.hpp"

#include <algorithm>
#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/topological_sort.hpp>
#include <iterator>
#include <limits>
#include <string>

#include "fbrl/bn/error.hpp"

namespace fbrl::bn {

TwoSliceStructure::TwoSliceStructure(std::vector<int> input_cardinalities,
                                     std::vector<int> output_cardinalities)
    : num_inputs_(static_cast<int>(input_cardinalities.size())),
      num_outputs_(static_cast<int>(output_cardinalities.size())) {
  cards_ = std::move(input_cardinalities);
  cards_.insert(cards_.end(), output_cardinalities.begin(), output_cardinalities.end());
  for (std::size_t i = 0; i < cards_.size(); ++i) {
    if (cards_[i] < 1) {
      throw InvalidArgument("node " + std::to_string(i) + " has cardinality " +
                            std::to_string(cards_[i]) + " (must be >= 1)");
    }
  }
  rebuild(std::vector<std::vector<int>>(num_outputs_));
}

std::vector<std::vector<int>> TwoSliceStructure::parent_lists() const {
  std::vector<std::vector<int>> lists(num_outputs_);
  for (int j = 0; j < num_outputs_; ++j) {
    auto p = parents(j);
    lists[j].assign(p.begin(), p.end());
  }
  return lists;
}

void TwoSliceStructure::set_parents(int output, std::vector<int> parents) {
  if (output < 0 || output >= num_outputs_) {
    throw InvalidArgument("output index " + std::to_string(output) + " out of range (there are " +
                          std::to_string(num_outputs_) + " outputs)");
  }
  auto lists = parent_lists();
  lists[output] = std::move(parents);
  rebuild(std::move(lists));
}

void TwoSliceStructure::rebuild(std::vector<std::vector<int>> lists) {
  const int n = num_nodes();
  std::vector<int> begin{0}, flat, strides, configs(num_outputs_);
  for (int j = 0; j < num_outputs_; ++j) {
    auto& ps = lists[j];
    std::sort(ps.begin(), ps.end());
    ps.erase(std::unique(ps.begin(), ps.end()), ps.end());
    std::int64_t product = 1;
    for (int p : ps) {
      if (p < 0 || p >= n) {
        throw InvalidArgument("parent id " + std::to_string(p) + " of output " + std::to_string(j) +
                              " is not a node (0.." + std::to_string(n - 1) + ")");
      }
      if (p == num_inputs_ + j) {
        throw InvalidArgument("output " + std::to_string(j) + " cannot be its own parent");
      }
      product *= cards_[p];
      if (product > std::numeric_limits<int>::max()) {
        throw InvalidArgument("output " + std::to_string(j) +
                              " has too many parent configurations");
      }
    }
    configs[j] = static_cast<int>(product);
    std::vector<int> s(ps.size());
    int stride = 1;
    for (int k = static_cast<int>(ps.size()) - 1; k >= 0; --k) {
      s[k] = stride;
      stride *= cards_[ps[k]];
    }
    flat.insert(flat.end(), ps.begin(), ps.end());
    strides.insert(strides.end(), s.begin(), s.end());
    begin.push_back(static_cast<int>(flat.size()));
  }
  // Acyclicity among outputs. The graph has an edge child -> parent, so DFS finishing order
  // (which boost::topological_sort emits) lists parents before children.
  using Graph = boost::adjacency_list<boost::vecS, boost::vecS, boost::directedS>;
  Graph g(num_outputs_);
  for (int j = 0; j < num_outputs_; ++j) {
    for (int p : lists[j]) {
      if (p >= num_inputs_) boost::add_edge(j, p - num_inputs_, g);
    }
  }
  std::vector<int> order;
  order.reserve(num_outputs_);
  try {
    std::vector<std::size_t> tmp;
    boost::topological_sort(g, std::back_inserter(tmp));
    for (auto v : tmp) order.push_back(static_cast<int>(v));
  } catch (const boost::not_a_dag&) {
    throw InvalidArgument("the parent sets make a directed cycle among the output nodes");
  }
  begin_ = std::move(begin);
  flat_parents_ = std::move(flat);
  flat_strides_ = std::move(strides);
  num_configs_ = std::move(configs);
  topo_ = std::move(order);
}

bool TwoSliceStructure::has_edge(int parent_node, int output) const {
  auto p = parents(output);
  return std::binary_search(p.begin(), p.end(), parent_node);
}

bool TwoSliceStructure::creates_cycle(int parent_node, int output) const {
  if (parent_node < num_inputs_) return false;
  const int target = num_inputs_ + output;
  if (parent_node == target) return true;
  if (has_edge(parent_node, output)) return false;
  // Cycle iff `target` is an ancestor of parent_node: walk up from parent_node.
  std::vector<char> seen(num_outputs_, 0);
  std::vector<int> stack{parent_node - num_inputs_};
  seen[parent_node - num_inputs_] = 1;
  while (!stack.empty()) {
    const int j = stack.back();
    stack.pop_back();
    for (int p : parents(j)) {
      if (p == target) return true;
      if (p >= num_inputs_ && !seen[p - num_inputs_]) {
        seen[p - num_inputs_] = 1;
        stack.push_back(p - num_inputs_);
      }
    }
  }
  return false;
}

}  // namespace fbrl::bn
