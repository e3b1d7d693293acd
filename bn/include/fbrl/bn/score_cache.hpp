// The score of every single-edge move from a current DAG, kept up to date as the DAG changes.
//
// A score-based search looks at every move (add, remove or reverse one edge) of the current DAG
// and takes one. The objective is the BD score plus the log structure prior, a sum of per-family
// terms, so a move changes one family (add, remove) or two (reverse). `ScoreCache` keeps
//
//   d[p][c] = objective change of toggling the edge p -> c (removing it when present, adding it
//             when absent); -inf when the structure prior (forbidden or required edge, maximum
//             in-degree) rules the toggle out,
//
// for every parent node p and child output c. d[p][c] depends on the parent set of c alone, so
// after a move only the columns of the children whose parent set changed are recomputed (one
// column for add and remove, two for reverse). A reversal of p -> c is d[p][c] (remove) plus
// d[c][p] (add c as a parent of p; c is not one already, the graph being acyclic).
//
// Family scores come from BDScore::family, the (node, parent set) cache shared by every search
// and sampler on one BDScore; BDScore::statistics() keeps the counts per family when asked for.
// Acyclicity is checked in O(1) for an addition and O(parents) for a reversal from ancestor bit
// sets over the output nodes, recomputed after each move.
//
// Not thread-safe (it drives a BDScore, which is not): one per thread.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "fbrl/bn/edit.hpp"
#include "fbrl/bn/score.hpp"
#include "fbrl/bn/structure.hpp"
#include "fbrl/bn/structure_prior.hpp"

namespace fbrl::bn {

/// The scores of one current structure and of every single-edge move from it, kept up to date
/// as moves are applied (only the families a move touches are rescored).
class ScoreCache {
 public:
  /// `start` must match the score's nodes and be admitted by `prior` (InvalidArgument otherwise).
  /// Both `score` and `prior` must outlive the cache.
  ScoreCache(BDScore& score, const StructurePrior& prior, TwoSliceStructure start);

  /// Replaces the current structure and recomputes every column (same checks as the constructor).
  void reset(TwoSliceStructure s);

  /// The current structure.
  [[nodiscard]] const TwoSliceStructure& structure() const { return s_; }
  /// The structure prior the moves are checked against.
  [[nodiscard]] const StructurePrior& prior() const { return *prior_; }
  /// The BD score the families are scored with.
  [[nodiscard]] BDScore& bd_score() const { return *score_; }
  /// BD score of the current structure (sum of its family scores).
  [[nodiscard]] double score() const { return total_score_; }
  /// log structure prior of the current structure (up to the prior's constant).
  [[nodiscard]] double log_prior() const { return total_prior_; }
  /// score() + log_prior(): what the searches maximise.
  [[nodiscard]] double objective() const { return total_score_ + total_prior_; }
  /// The family score of output `c` under its current parents.
  [[nodiscard]] double family_score(int c) const { return family_[c]; }

  /// Does `e` keep the structure a DAG admitted by the prior (required edges kept, no forbidden
  /// edge, in-degree bound)? False for an edit that is not applicable (missing edge, bad ids).
  [[nodiscard]] bool allowed(const EdgeEdit& e) const;
  /// objective(after e) - objective(); e must be allowed (checked only in debug builds).
  [[nodiscard]] double delta(const EdgeEdit& e) const;
  /// Applies an allowed edit (InvalidArgument otherwise) and recomputes the changed columns.
  void apply(const EdgeEdit& e);

  /// Calls f(edit, delta) for every allowed move whose result has a finite objective, in a fixed
  /// order: children by output index, then parents by node id, remove before reverse.
  template <class F>
  void for_each_move(F&& f) const {
    const int ni = s_.num_inputs(), no = s_.num_outputs(), nn = s_.num_nodes();
    for (int c = 0; c < no; ++c) {
      for (int p = 0; p < nn; ++p) {
        if (p == ni + c) continue;
        const double d = d_[idx(p, c)];
        if (adj_[idx(p, c)]) {
          if (d != -HUGE_VAL) f(EdgeEdit{EditKind::kRemove, p, c}, d);
          if (p >= ni && d != -HUGE_VAL && reverse_allowed(p, c)) {
            const double back = d_[idx(ni + c, p - ni)];
            if (back != -HUGE_VAL) f(EdgeEdit{EditKind::kReverse, p, c}, d + back);
          }
        } else if (d != -HUGE_VAL && (p < ni || !is_ancestor(c, p - ni))) {
          f(EdgeEdit{EditKind::kAdd, p, c}, d);
        }
      }
    }
  }

  /// Number of columns recomputed since construction (num_outputs() per reset, then one per
  /// changed parent set): lets tests check that a move recomputes only what it changed.
  [[nodiscard]] std::int64_t columns_recomputed() const { return columns_recomputed_; }

 private:
  [[nodiscard]] std::size_t idx(int parent, int child) const {
    return static_cast<std::size_t>(parent) * static_cast<std::size_t>(s_.num_outputs()) +
           static_cast<std::size_t>(child);
  }
  /// Is output a an ancestor of output b (a path a ~> b)?
  [[nodiscard]] bool is_ancestor(int a, int b) const {
    return (anc_[static_cast<std::size_t>(b) * words_ + static_cast<std::size_t>(a >> 6)] >>
            (a & 63)) &
           1U;
  }
  [[nodiscard]] bool reverse_allowed(int parent, int child) const;
  void recompute_column(int c);
  void recompute_ancestors();
  void recompute_totals();

  BDScore* score_;
  const StructurePrior* prior_;
  TwoSliceStructure s_;
  std::vector<double> d_;             // [parent node][child output]
  std::vector<char> adj_;             // [parent node][child output]
  std::vector<double> family_;        // family score per output
  std::vector<double> family_prior_;  // log prior term per output
  std::vector<std::uint64_t> anc_;    // [output][word]: bit a set when a is an ancestor
  std::size_t words_ = 0;
  std::vector<int> scratch_;
  double total_score_ = 0.0;
  double total_prior_ = 0.0;
  std::int64_t columns_recomputed_ = 0;
};

}  // namespace fbrl::bn
