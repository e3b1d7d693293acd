// Single-edge edits of a TwoSliceStructure: add, remove or reverse one edge.
#pragma once

#include <string>

#include "fbrl/bn/structure.hpp"

namespace fbrl::bn {

enum class EditKind { kAdd, kRemove, kReverse };

/// One edge edit. `parent` is a node id and `child` an OUTPUT index (node num_inputs() + child),
/// so the edge is parent -> output_node(child). A reverse turns parent -> child into
/// child -> parent; it needs `parent` to be an output node.
struct EdgeEdit {
  /// Add, remove or reverse the edge.
  EditKind kind = EditKind::kAdd;
  /// The parent's node id.
  int parent = 0;
  /// The child's output index.
  int child = 0;
  /// Same kind and same edge.
  friend bool operator==(const EdgeEdit&, const EdgeEdit&) = default;
};

/// Can `e` be applied to `s` without breaking the structure's invariants (edge present for
/// remove/reverse, absent for add, ids valid, no cycle afterwards)? Priors (in-degree, forbidden
/// edges) are not considered here.
[[nodiscard]] bool is_applicable(const TwoSliceStructure& s, const EdgeEdit& e);

/// Applies `e` to `s`; InvalidArgument (and `s` unchanged) when it is not applicable.
void apply_edit(TwoSliceStructure& s, const EdgeEdit& e);

/// "add 3 -> 5" style description, in node ids.
[[nodiscard]] std::string to_string(const TwoSliceStructure& s, const EdgeEdit& e);

}  // namespace fbrl::bn
