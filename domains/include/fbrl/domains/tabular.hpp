// The tabular (flat) prior of a factored domain, for BA-POMCP.
//
// BA-POMCP ignores the factorization: it keeps Dirichlet counts over flat states. Its prior is
// the domain's factored prior under the TRUE structure, flattened:
//
//   transition counts  N(s, a, s') = C_T(s, a) * prod_i P_prior(s'_i | parents)
//   observation counts N(a, s', o) = C_O(a, s') * prod_k P_prior(o_k | parents)
//
// where P_prior is the expected CPT of the prior counts (prior_counts under true_structure) and
// the row total C_T (C_O) is the smallest row total among the next-state (observation) nodes at
// that configuration. So a row in which some node is learned gets that node's total C (e.g.
// Collision Avoidance: 10 x (0.9, 0.05, 0.05) over the three reachable s'), and a row made only
// of known nodes gets the large known count (e.g. Tiger's listen transitions: 10^4 on s' = s).
//
// Most s' have zero count, so both tables are stored as sparse rows (CSR): row r lists its
// non-zero columns in increasing order with their counts and the row total.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "fbrl/domains/factored_domain.hpp"
#include "fbrl/domains/flat_pomdp.hpp"

namespace fbrl::domains {

/// Sparse rows of non-negative counts (compressed sparse rows, columns ascending in a row).
struct SparseCounts {
  /// The number of columns of every row.
  std::int64_t num_columns = 0;
  std::vector<std::int64_t> row_begin{0};  ///< row r is entries [row_begin[r], row_begin[r+1])
  /// The column of each stored entry, row by row.
  std::vector<std::int64_t> column;
  /// The count of each stored entry, row by row.
  std::vector<double> count;
  /// The total count of each row.
  std::vector<double> row_total;

  /// The number of rows.
  [[nodiscard]] std::int64_t num_rows() const {
    return static_cast<std::int64_t>(row_begin.size()) - 1;
  }
  /// The number of stored entries.
  [[nodiscard]] std::int64_t num_entries() const {
    return static_cast<std::int64_t>(column.size());
  }
  /// The columns of row `row`, ascending.
  [[nodiscard]] std::span<const std::int64_t> columns(std::int64_t row) const {
    return std::span<const std::int64_t>(column).subspan(
        static_cast<std::size_t>(row_begin[row]),
        static_cast<std::size_t>(row_begin[row + 1] - row_begin[row]));
  }
  /// The counts of row `row`, in the order of columns(row).
  [[nodiscard]] std::span<const double> counts(std::int64_t row) const {
    return std::span<const double>(count).subspan(
        static_cast<std::size_t>(row_begin[row]),
        static_cast<std::size_t>(row_begin[row + 1] - row_begin[row]));
  }
  /// The count of (row, col); 0 when the entry is absent. Binary search.
  [[nodiscard]] double at(std::int64_t row, std::int64_t col) const;
  /// Writes row `row` densely into `dense` (size num_columns): zeros, then the stored counts.
  void scatter(std::int64_t row, std::span<double> dense) const;
  /// Appends a row (columns must be ascending and < num_columns, counts >= 0; InvalidArgument).
  void push_row(std::span<const std::int64_t> cols, std::span<const double> counts);
};

/// A flat BA-POMDP prior.
struct TabularPrior {
  /// The number of flat states.
  std::int64_t num_states = 0;
  /// The number of actions.
  int num_actions = 0;
  /// The number of flat observations.
  std::int64_t num_observations = 0;
  /// Row s * num_actions + a, column s'.
  SparseCounts transitions;
  /// Row a * num_states + s', column o.
  SparseCounts observations;
  /// The start distribution over flat states (dense, sums to 1).
  std::vector<double> start;

  /// The row of `transitions` for (s, a).
  [[nodiscard]] std::int64_t transition_row(std::int64_t s, int a) const {
    return s * num_actions + a;
  }
  /// The row of `observations` for (a, s').
  [[nodiscard]] std::int64_t observation_row(int a, std::int64_t s_next) const {
    return a * num_states + s_next;
  }
};

/// Settings of make_tabular_prior and make_tabular_truth.
struct TabularPriorOptions {
  /// Refuse domains whose flat model would have more entries than this (InvalidArgument).
  std::int64_t max_entries = 50'000'000;
};

/// The known reward and terminal functions of a factored domain on FLAT state indices, as
/// BA-POMCP's KnownRewardTerminal wants them: reward(s, a, s') and terminal(s, a, s'). Decodes
/// into a stack buffer, so calls allocate nothing and are thread-safe. Copies what it needs from
/// the domain (it does not keep a reference). InvalidArgument when the domain has more than
/// kMaxFeatures state features.
class FlatRewardTerminal {
 public:
  /// The most state features a domain may have.
  static constexpr int kMaxFeatures = 64;
  /// Copies what it needs of `domain`'s reward, terminal and state space.
  explicit FlatRewardTerminal(const FactoredDomain& domain);
  /// r(s, a, s') on flat state indices.
  [[nodiscard]] double reward(std::int64_t s, int a, std::int64_t s_next) const;
  /// Whether (s, a, s') ends the episode, on flat state indices.
  [[nodiscard]] bool terminal(std::int64_t s, int a, std::int64_t s_next) const;

 private:
  bn::FactoredSpace space_;
  RewardFunction reward_;
  TerminalFunction terminal_;
};

/// Flattens the domain's prior under its true structure (see the file comment). Throws
/// InvalidArgument when |S| or |O| does not fit, or the result exceeds options.max_entries.
[[nodiscard]] TabularPrior make_tabular_prior(const FactoredDomain& domain,
                                              const TabularPriorOptions& options = {});

/// The flat true model in the same sparse layout (counts are probabilities, totals 1): handy for
/// tests and for planners that need the flat truth.
[[nodiscard]] TabularPrior make_tabular_truth(const FactoredDomain& domain,
                                              const TabularPriorOptions& options = {});

/// The BA-POMDP prior of a flat POMDP: the counts of every transition row (s, a) and observation
/// row (a, s') are `total_count` times the probabilities of `mean` (so the prior's expected model
/// is `mean`, and an entry `mean` gives probability zero stays impossible); the start
/// distribution is `mean`'s. Throws InvalidArgument unless total_count is finite and > 0.
[[nodiscard]] TabularPrior make_tabular_prior(const FlatPomdp& mean, double total_count);

}  // namespace fbrl::domains
