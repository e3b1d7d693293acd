#include "fbrl/bn/structure_prior.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "fbrl/bn/error.hpp"

namespace fbrl::bn {

StructurePrior::StructurePrior(int num_inputs, int num_outputs, double edge_probability,
                               bool allow_intra_slice)
    : num_inputs_(num_inputs), num_outputs_(num_outputs) {
  if (num_inputs < 0 || num_outputs < 0) {
    throw InvalidArgument("structure prior needs non-negative node counts");
  }
  if (!(edge_probability >= 0.0 && edge_probability <= 1.0)) {
    throw InvalidArgument("edge probability " + std::to_string(edge_probability) +
                          " is outside [0, 1]");
  }
  prob_.assign(static_cast<std::size_t>(num_nodes()) * num_outputs_, 0.0);
  max_in_.assign(static_cast<std::size_t>(num_outputs_), std::numeric_limits<int>::max());
  for (int p = 0; p < num_nodes(); ++p) {
    for (int c = 0; c < num_outputs_; ++c) {
      const bool intra = p >= num_inputs_;
      if (p == num_inputs_ + c || (intra && !allow_intra_slice)) continue;
      prob_[static_cast<std::size_t>(p) * num_outputs_ + c] = edge_probability;
    }
  }
  rebuild_lists();
}

void StructurePrior::set_edge_probability(int parent, int child, double p) {
  if (parent < 0 || parent >= num_nodes() || child < 0 || child >= num_outputs_) {
    throw InvalidArgument("edge " + std::to_string(parent) + " -> output " + std::to_string(child) +
                          " is not an edge of the prior's nodes");
  }
  if (!(p >= 0.0 && p <= 1.0)) {
    throw InvalidArgument("edge probability " + std::to_string(p) + " is outside [0, 1]");
  }
  if (parent == num_inputs_ + child && p > 0.0) {
    throw InvalidArgument("a self-loop cannot have a positive probability");
  }
  prob_[static_cast<std::size_t>(parent) * num_outputs_ + child] = p;
  rebuild_lists();
}

void StructurePrior::set_max_in_degree(int k) {
  if (k < 0) throw InvalidArgument("maximum in-degree must be >= 0, got " + std::to_string(k));
  std::fill(max_in_.begin(), max_in_.end(), k);
}

void StructurePrior::set_max_in_degree(int child, int k) {
  if (child < 0 || child >= num_outputs_) {
    throw InvalidArgument("maximum in-degree of output " + std::to_string(child) +
                          ": the prior has " + std::to_string(num_outputs_) + " outputs");
  }
  if (k < 0) {
    throw InvalidArgument("maximum in-degree of output " + std::to_string(child) +
                          " must be >= 0, got " + std::to_string(k));
  }
  max_in_[static_cast<std::size_t>(child)] = k;
}

int StructurePrior::max_in_degree() const {
  return max_in_.empty() ? 0 : *std::max_element(max_in_.begin(), max_in_.end());
}

void StructurePrior::rebuild_lists() {
  candidates_.clear();
  required_.clear();
  for (int c = 0; c < num_outputs_; ++c) {
    for (int p = 0; p < num_nodes(); ++p) {
      const double q = edge_probability(p, c);
      if (q >= 1.0) required_.push_back({p, c});
      if (q > 0.0 && q < 1.0) candidates_.push_back({p, c});
    }
  }
}

void StructurePrior::check_shape(const TwoSliceStructure& s) const {
  if (s.num_inputs() != num_inputs_ || s.num_outputs() != num_outputs_) {
    throw InvalidArgument("structure prior over " + std::to_string(num_inputs_) + " inputs and " +
                          std::to_string(num_outputs_) + " outputs applied to a structure with " +
                          std::to_string(s.num_inputs()) + " and " +
                          std::to_string(s.num_outputs()));
  }
}

bool StructurePrior::admits(const TwoSliceStructure& s) const {
  check_shape(s);
  for (const Edge& e : required_) {
    if (!s.has_edge(e.parent, e.child)) return false;
  }
  for (int c = 0; c < num_outputs_; ++c) {
    const auto ps = s.parents(c);
    if (static_cast<int>(ps.size()) > max_in_degree(c)) return false;
    for (int p : ps) {
      if (edge_probability(p, c) <= 0.0) return false;
    }
  }
  return true;
}

double StructurePrior::edge_term(int parent, int child, bool present) const {
  const double p = edge_probability(parent, child);
  return present ? std::log(p) : std::log1p(-p);
}

double StructurePrior::log_prior(const TwoSliceStructure& s) const {
  if (!admits(s)) return -HUGE_VAL;
  double lp = 0.0;
  for (const Edge& e : candidates_)
    lp += edge_term(e.parent, e.child, s.has_edge(e.parent, e.child));
  return lp;
}

double StructurePrior::log_prior_delta(const TwoSliceStructure& s, const EdgeEdit& e) const {
  check_shape(s);
  auto add = [&](int parent, int child) {
    const double p = edge_probability(parent, child);
    if (p <= 0.0) return -HUGE_VAL;
    if (static_cast<int>(s.parents(child).size()) + 1 > max_in_degree(child)) return -HUGE_VAL;
    return p >= 1.0 ? 0.0 : std::log(p) - std::log1p(-p);
  };
  auto remove = [&](int parent, int child) {
    const double p = edge_probability(parent, child);
    if (p >= 1.0) return -HUGE_VAL;
    return p <= 0.0 ? 0.0 : std::log1p(-p) - std::log(p);
  };
  switch (e.kind) {
    case EditKind::kAdd:
      return add(e.parent, e.child);
    case EditKind::kRemove:
      return remove(e.parent, e.child);
    case EditKind::kReverse: {
      if (s.is_input(e.parent)) return -HUGE_VAL;
      const int new_child = e.parent - num_inputs_;
      return remove(e.parent, e.child) + add(num_inputs_ + e.child, new_child);
    }
  }
  return -HUGE_VAL;
}

void StructurePrior::add_required_edges(TwoSliceStructure& s) const {
  check_shape(s);
  for (const Edge& e : required_) {
    if (!s.has_edge(e.parent, e.child)) {
      auto ps = s.parents(e.child);
      std::vector<int> next(ps.begin(), ps.end());
      next.push_back(e.parent);
      s.set_parents(e.child, std::move(next));
    }
  }
}

Proposal toggle_proposal(const TwoSliceStructure& s, const StructurePrior& prior, int index) {
  const Edge e = prior.candidates()[index];
  Proposal p;
  p.log_proposal_ratio = 0.0;
  if (s.has_edge(e.parent, e.child)) {
    p.edit = {EditKind::kRemove, e.parent, e.child};
    p.legal = true;
  } else {
    p.edit = {EditKind::kAdd, e.parent, e.child};
    p.legal = !s.creates_cycle(e.parent, e.child) &&
              static_cast<int>(s.parents(e.child).size()) < prior.max_in_degree(e.child);
  }
  return p;
}

Proposal propose_toggle(const TwoSliceStructure& s, const StructurePrior& prior, Rng& rng) {
  const auto n = prior.candidates().size();
  if (n == 0) return {};
  return toggle_proposal(s, prior, static_cast<int>(rng.below(n)));
}

std::vector<Edge> reversible_edges(const TwoSliceStructure& s, const StructurePrior& prior) {
  std::vector<Edge> out;
  for (int c = 0; c < s.num_outputs(); ++c) {
    for (int p : s.parents(c)) {
      if (s.is_input(p)) continue;
      if (prior.is_candidate(p, c) && prior.is_candidate(s.output_node(c), p - s.num_inputs())) {
        out.push_back({p, c});
      }
    }
  }
  return out;
}

Proposal reverse_proposal(const TwoSliceStructure& s, const StructurePrior& prior, int index) {
  const auto edges = reversible_edges(s, prior);
  const Edge e = edges[index];
  Proposal p;
  p.edit = {EditKind::kReverse, e.parent, e.child};
  const int new_child = e.parent - s.num_inputs();
  if (static_cast<int>(s.parents(new_child).size()) + 1 > prior.max_in_degree(new_child) ||
      !is_applicable(s, p.edit)) {
    p.legal = false;
    return p;
  }
  TwoSliceStructure t = s;
  apply_edit(t, p.edit);
  p.legal = true;
  p.log_proposal_ratio = std::log(static_cast<double>(edges.size())) -
                         std::log(static_cast<double>(reversible_edges(t, prior).size()));
  return p;
}

Proposal propose_reverse(const TwoSliceStructure& s, const StructurePrior& prior, Rng& rng) {
  const auto n = reversible_edges(s, prior).size();
  if (n == 0) return {};
  return reverse_proposal(s, prior, static_cast<int>(rng.below(n)));
}

}  // namespace fbrl::bn
