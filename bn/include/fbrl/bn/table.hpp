// Dirichlet counts (or a CPT) of one node: a [parent configuration][value] table of non-negative
// numbers, row-major, with cached row totals.
//
// The same type serves three roles: Dirichlet counts (prior plus observed), the expected CPT
// (count / row total, a view computed on the fly), and a plain CPT (rows that sum to 1). A row
// whose total is 0 is read as uniform. A cell with count 0 has probability exactly 0, so it is
// never sampled and its log-probability is -inf (never NaN).
#pragma once

#include <cassert>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "fbrl/bn/random.hpp"

namespace fbrl::bn {

/// The cell of a row of non-negative weights whose cumulative interval holds `u`, for u drawn
/// uniformly from [0, row total): the first v with u < row[0] + ... + row[v]. Never a zero cell
/// (its partial sum equals the one before). Rounding can put u at or above the accumulated sum;
/// then the last positive cell (0 when none is).
///
/// A short row (a CPT row) is scanned to its end, counting the partial sums at or below u: no
/// branch depends on the data, which matters when the hit moves from call to call. A long row (a
/// tabular transition row) stops at the hit, which saves more than a mispredicted branch costs.
/// Both compute the same partial sums, so the result is the same bit for bit.
[[nodiscard]] inline int pick_cell(const double* row, int cardinality, double u) noexcept {
  constexpr int kBranchFreeCells = 16;
  double acc = 0.0;
  int v = 0;
  if (cardinality <= kBranchFreeCells) {
    for (int k = 0; k < cardinality; ++k) {
      acc += row[k];
      v += acc <= u ? 1 : 0;
    }
    if (v < cardinality) return v;
  } else {
    for (; v < cardinality; ++v) {
      acc += row[v];
      if (u < acc) return v;
    }
  }
  v = cardinality - 1;
  while (v > 0 && !(row[v] > 0.0)) --v;
  return v;
}

/// A cell of a row of non-negative counts drawn in proportion to them (pick_cell with a uniform
/// draw scaled by the row total); a row whose total is not positive is uniform.
[[nodiscard]] inline int sample_cell(const double* row, int cardinality, double total,
                                     Rng& rng) noexcept {
  if (!(total > 0.0)) return static_cast<int>(rng.below(static_cast<std::uint64_t>(cardinality)));
  return pick_cell(row, cardinality, rng.uniform() * total);
}

/// A table of non-negative counts, num_configs rows of cardinality cells: a CPT's Dirichlet
/// counts, or its probabilities (each row read as counts / row total).
class CountTable {
 public:
  CountTable() = default;
  /// num_configs x cardinality cells set to `fill` (>= 0, finite). Throws InvalidArgument on
  /// non-positive sizes or a bad fill.
  CountTable(int num_configs, int cardinality, double fill = 0.0);

  /// The number of rows (parent configurations).
  [[nodiscard]] int num_configs() const { return num_configs_; }
  /// The number of cells per row (values of the child).
  [[nodiscard]] int cardinality() const { return cardinality_; }
  /// The count of (config, value).
  [[nodiscard]] double count(int config, int value) const {
    assert(in_range(config, value));
    return data_[static_cast<std::size_t>(config) * cardinality_ + value];
  }
  /// Cached sum of row `config`.
  [[nodiscard]] double total(int config) const { return totals_[config]; }
  /// Row `config`: cardinality() counts.
  [[nodiscard]] std::span<const double> row(int config) const {
    return {data_.data() + static_cast<std::size_t>(config) * cardinality_,
            static_cast<std::size_t>(cardinality_)};
  }
  /// Replaces a row. Throws InvalidArgument on a wrong size or a negative / non-finite entry.
  void set_row(int config, std::span<const double> counts);
  /// Sets one cell (>= 0, finite; InvalidArgument otherwise) and updates the row total.
  void set(int config, int value, double count);
  /// Sets every cell to `fill`.
  void fill(double value);
  /// Adds `amount` to a cell and its row total. Hot path: checked only in debug builds.
  void add(int config, int value, double amount = 1.0) {
    assert(in_range(config, value));
    data_[static_cast<std::size_t>(config) * cardinality_ + value] += amount;
    totals_[config] += amount;
  }
  /// Adds another table of the same shape cell by cell (InvalidArgument on a shape mismatch).
  void add(const CountTable& other);
  /// count / total; a row with total 0 is uniform.
  [[nodiscard]] double expected(int config, int value) const {
    const double t = totals_[config];
    return t > 0.0 ? count(config, value) / t : 1.0 / cardinality_;
  }
  /// log(expected): -inf for a zero cell in a non-empty row, never NaN.
  [[nodiscard]] double log_expected(int config, int value) const {
    const double t = totals_[config];
    if (!(t > 0.0)) return -std::log(static_cast<double>(cardinality_));
    const double c = count(config, value);
    return c > 0.0 ? std::log(c) - std::log(t) : -std::numeric_limits<double>::infinity();
  }
  /// A value drawn from the expected row; never a zero cell (uniform for an empty row).
  [[nodiscard]] int sample(int config, Rng& rng) const {
    return sample_cell(data_.data() + static_cast<std::size_t>(config) * cardinality_, cardinality_,
                       totals_[config], rng);
  }
  /// out = one Dirichlet draw per row with the counts as parameters: a table of probabilities
  /// (every row total 1). Zero cells stay exactly 0; tiny parameters are handled in log space; a
  /// row of zeros becomes uniform. Resizes `out` only when its shape differs.
  void sample_dirichlet(Rng& rng, CountTable& out) const;
  /// Row `config` of sample_dirichlet only: out's row `config` becomes one Dirichlet draw with
  /// that row's counts as parameters, the other rows are untouched. `out` must have this
  /// table's shape (fbrl::InvalidArgument otherwise). Allocation-free.
  void sample_dirichlet_row(int config, Rng& rng, CountTable& out) const;
  /// All cells, row-major.
  [[nodiscard]] std::span<const double> data() const { return data_; }
  /// Sum of all cells.
  [[nodiscard]] double grand_total() const;

  /// Same shape and the same cells (row totals included).
  friend bool operator==(const CountTable& a, const CountTable& b) {
    return a.num_configs_ == b.num_configs_ && a.cardinality_ == b.cardinality_ &&
           a.data_ == b.data_;
  }

 private:
  [[nodiscard]] bool in_range(int config, int value) const {
    return config >= 0 && config < num_configs_ && value >= 0 && value < cardinality_;
  }
  void recompute_total(int config);

  int num_configs_ = 0;
  int cardinality_ = 0;
  std::vector<double> data_;
  std::vector<double> totals_;
};

}  // namespace fbrl::bn
