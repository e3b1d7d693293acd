#include "fbrl/bn/edit.hpp"

#include <algorithm>
#include <vector>

#include "fbrl/bn/error.hpp"

namespace fbrl::bn {
namespace {

bool ids_valid(const TwoSliceStructure& s, const EdgeEdit& e) {
  return e.parent >= 0 && e.parent < s.num_nodes() && e.child >= 0 && e.child < s.num_outputs() &&
         e.parent != s.output_node(e.child);
}

std::vector<int> without(std::span<const int> ps, int p) {
  std::vector<int> out;
  out.reserve(ps.size());
  for (int q : ps) {
    if (q != p) out.push_back(q);
  }
  return out;
}

}  // namespace

bool is_applicable(const TwoSliceStructure& s, const EdgeEdit& e) {
  if (!ids_valid(s, e)) return false;
  switch (e.kind) {
    case EditKind::kAdd:
      return !s.has_edge(e.parent, e.child) && !s.creates_cycle(e.parent, e.child);
    case EditKind::kRemove:
      return s.has_edge(e.parent, e.child);
    case EditKind::kReverse: {
      if (s.is_input(e.parent) || !s.has_edge(e.parent, e.child)) return false;
      TwoSliceStructure t = s;
      t.set_parents(e.child, without(s.parents(e.child), e.parent));
      return !t.creates_cycle(s.output_node(e.child), e.parent - s.num_inputs());
    }
  }
  return false;
}

void apply_edit(TwoSliceStructure& s, const EdgeEdit& e) {
  if (!is_applicable(s, e)) {
    throw InvalidArgument("edit '" + to_string(s, e) + "' is not applicable to the structure");
  }
  switch (e.kind) {
    case EditKind::kAdd: {
      auto ps = s.parents(e.child);
      std::vector<int> next(ps.begin(), ps.end());
      next.push_back(e.parent);
      s.set_parents(e.child, std::move(next));
      break;
    }
    case EditKind::kRemove:
      s.set_parents(e.child, without(s.parents(e.child), e.parent));
      break;
    case EditKind::kReverse: {
      TwoSliceStructure t = s;
      t.set_parents(e.child, without(s.parents(e.child), e.parent));
      const int parent_output = e.parent - s.num_inputs();
      auto ps = t.parents(parent_output);
      std::vector<int> next(ps.begin(), ps.end());
      next.push_back(s.output_node(e.child));
      t.set_parents(parent_output, std::move(next));
      s = std::move(t);
      break;
    }
  }
}

std::string to_string(const TwoSliceStructure& s, const EdgeEdit& e) {
  const char* kind = e.kind == EditKind::kAdd      ? "add"
                     : e.kind == EditKind::kRemove ? "remove"
                                                   : "reverse";
  return std::string(kind) + " " + std::to_string(e.parent) + " -> " +
         std::to_string(s.num_inputs() + e.child);
}

}  // namespace fbrl::bn
