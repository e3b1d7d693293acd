// Comparing two structures over the same nodes, and fitting a network's tables to data.
//
// Structural Hamming distance (SHD) of two DAGs: the number of node pairs {u, v} whose edge
// differs (absent in one and present in the other, or present in both with opposite directions).
// Each such pair costs one edit: an insertion, a deletion or a reversal.
//
// Markov equivalence: two DAGs encode the same independences iff they have the same skeleton and
// the same v-structures (u -> w <- v with u and v not adjacent). Every equivalence class is
// represented by its CPDAG (completed partially directed graph): the skeleton with the edges
// that every member orients the same way directed and the others undirected. `cpdag` builds it
// from the v-structures with Meek's orientation rules 1-3, which suffice when no other edge is
// known. The SHD of two CPDAGs counts the pairs whose mark differs (absent, u -> v, v -> u,
// undirected); score-equivalent scores (BDeu, BDe) cannot tell DAGs of one class apart, so the
// CPDAG distance is the fair one for judging a learned structure.
//
// Distances and equivalence compare structures with the same inputs and outputs; input nodes
// take part as ordinary nodes (they only ever have outgoing edges).
#pragma once

#include <vector>

#include "fbrl/bn/dataset.hpp"
#include "fbrl/bn/network.hpp"
#include "fbrl/bn/score.hpp"
#include "fbrl/bn/structure.hpp"

namespace fbrl::bn {

/// How two DAGs differ: the pairs adjacent only in `b` (extra), only in `a` (missing), and in both
/// with opposite directions (reversed). shd = extra + missing + reversed.
struct StructureDifference {
  /// Pairs adjacent in `b` only.
  int extra = 0;
  /// Pairs adjacent in `a` only.
  int missing = 0;
  /// Pairs adjacent in both, with opposite directions.
  int reversed = 0;
  /// The structural Hamming distance: extra + missing + reversed.
  [[nodiscard]] int shd() const { return extra + missing + reversed; }
};

/// The difference of `b` from `a` (InvalidArgument when their node counts differ).
[[nodiscard]] StructureDifference compare_structures(const TwoSliceStructure& a,
                                                     const TwoSliceStructure& b);

/// compare_structures(a, b).shd().
[[nodiscard]] int structural_hamming_distance(const TwoSliceStructure& a,
                                              const TwoSliceStructure& b);

/// A CPDAG as an adjacency matrix over node ids: mark[u * n + v] is 1 when u -> v is directed,
/// and both mark[u * n + v] and mark[v * n + u] are 1 for an undirected edge u - v.
struct Cpdag {
  /// Number of nodes (node ids 0..num_nodes-1).
  int num_nodes = 0;
  /// The marks, row-major: mark[u * num_nodes + v].
  std::vector<char> mark;
  /// u -> v is a directed edge of the CPDAG.
  [[nodiscard]] bool directed(int u, int v) const {
    return mark[static_cast<std::size_t>(u) * num_nodes + v] != 0 &&
           mark[static_cast<std::size_t>(v) * num_nodes + u] == 0;
  }
  /// u - v is an undirected edge (the class holds both directions).
  [[nodiscard]] bool undirected(int u, int v) const {
    return mark[static_cast<std::size_t>(u) * num_nodes + v] != 0 &&
           mark[static_cast<std::size_t>(v) * num_nodes + u] != 0;
  }
  /// u and v are joined by an edge, directed either way or undirected.
  [[nodiscard]] bool adjacent(int u, int v) const {
    return mark[static_cast<std::size_t>(u) * num_nodes + v] != 0 ||
           mark[static_cast<std::size_t>(v) * num_nodes + u] != 0;
  }
  /// Equal marks on the same nodes.
  friend bool operator==(const Cpdag&, const Cpdag&) = default;
};

/// The CPDAG of the equivalence class of `s`.
[[nodiscard]] Cpdag cpdag(const TwoSliceStructure& s);

/// Number of node pairs whose mark differs between the CPDAGs of `a` and `b`.
[[nodiscard]] int cpdag_hamming_distance(const TwoSliceStructure& a, const TwoSliceStructure& b);

/// Same skeleton and same v-structures (InvalidArgument when the node counts differ).
[[nodiscard]] bool markov_equivalent(const TwoSliceStructure& a, const TwoSliceStructure& b);

/// A network with structure `s` whose tables are the posterior-mean CPTs given `data`: cell
/// (e, v) is (N[e, v] + a[e, v]) / (N_e + a_e) with a the prior counts of `prior` (a row with no
/// data and no prior counts is uniform). Every row sums to 1. Dataset columns are node ids.
[[nodiscard]] Network fit_network(const Dataset& data, const TwoSliceStructure& s,
                                  const PriorCounts& prior);

}  // namespace fbrl::bn
