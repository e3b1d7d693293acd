// Tabular Dirichlet counts for Bayes-adaptive planning, shared between particles copy-on-write.
//
// A BA-POMDP particle carries its own counts: one row per (s, a) over next states s' (the
// transition counts) and one row per (a, s') over observations o (the observation counts). A
// belief of K particles would need K copies of those tables; after resampling most particles are
// copies of a few ancestors, and one real step changes only two rows per particle. So the tables
// are stored as a persistent array (the BA-POMCP paper's "linking states" idea):
//
//   CowRows -> Top (one per distinct table) -> Pages of 32 row pointers -> Rows of counts
//
// Copying a CowRows shares everything (one reference count). Writing a row through the public
// API (add, set_row) first makes the path to it unique: it clones the Top if another CowRows
// shares it (page pointers, not the rows), the Page if shared, and the Row if shared; then it
// writes. A real belief update therefore costs two row copies per particle, and unchanged rows
// stay shared by every particle that descends from the same ancestor.
//
// Each row keeps a lower bound of its first non-zero column (`add` and `set_row` maintain it; the
// in-place simulation increments only touch drawn cells, which are at or after it, or rows of
// zeros, whose bound is 0), and draws (`sample`) start their scan there: a tabular transition
// row over |S| next states typically has a few non-zero cells.
//
// Rows are reference counted with atomics and the uniqueness test uses acquire ordering, so
// different particles may be updated on different threads at the same time (one particle per
// thread at a time).
//
// # In-place simulation access
//
// BA-POMCP increments counts during a simulation and undoes the increments when it ends, without
// copying anything. `mutable_row_for_simulation` gives that access: it writes through to the
// stored row EVEN IF OTHER PARTICLES SHARE IT. That is sound only while (1) every write is
// undone exactly before anyone else reads the row (BaPomdp restores the saved values at
// end_simulation) and (2) nothing else reads or writes these counts meanwhile (the search and the
// belief update never overlap, and one belief is searched by one planner at a time). Within one
// table no two rows alias each other, so the in-place writes never leak between rows.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/bn/table.hpp"

namespace fbrl::planning {

namespace detail {

/// A row of counts with its cached total; the counts follow the header in the same allocation.
/// Every count before column `first` is zero (a lower bound of the first non-zero column, 0 for
/// a row of zeros): draws start their scan there.
struct CountRow {
  std::atomic<std::int32_t> refs;
  std::int32_t length;
  double total;
  std::int32_t first;
  [[nodiscard]] double* data() noexcept { return reinterpret_cast<double*>(this + 1); }
  [[nodiscard]] const double* data() const noexcept {
    return reinterpret_cast<const double*>(this + 1);
  }
};
static_assert(sizeof(CountRow) % alignof(double) == 0);

// 32 rows per page: copying a shared page retains each of its rows (an atomic increment on
// the row's own cache line), copying a shared top retains each page; 32 balances the two for
// the reference domains' tables (hundreds to a few thousand rows).
inline constexpr int kRowPageBits = 5;
inline constexpr std::int64_t kRowPageSize = std::int64_t{1} << kRowPageBits;

struct RowPage {
  std::atomic<std::int32_t> refs;
  CountRow* rows[kRowPageSize];
};

struct RowTop {
  std::atomic<std::int32_t> refs;
  std::int32_t row_length;
  std::int64_t num_rows;
  std::vector<RowPage*> pages;
};

}  // namespace detail

/// What a set of CowRows tables occupies once shared parts are counted once.
struct CountMemory {
  std::size_t bytes = 0;        ///< distinct tops, pages and rows
  std::size_t rows = 0;         ///< distinct rows
  std::size_t pages = 0;        ///< distinct pages
  std::size_t tables = 0;       ///< distinct tops
  std::size_t dense_bytes = 0;  ///< ONE dense copy (counts + row totals) of one table/particle
};

/// A copy-on-write array of equally long count rows (see the header comment).
class CowRows {
 public:
  /// Rows of at most this many cells are drawn by scanning them whole (bn::sample_cell, without
  /// a branch on where the hit is); longer ones start at their first non-zero bound (sample()).
  static constexpr int kShortRow = 16;

  CowRows() = default;
  /// `num_rows` rows of `row_length` counts, every count `fill` (>= 0, finite). Every row is a
  /// separate allocation (rows of one table never alias). Throws InvalidArgument on bad sizes.
  CowRows(std::int64_t num_rows, int row_length, double fill = 0.0);
  /// Shares `other`'s rows (no copy until a write).
  CowRows(const CowRows& other) noexcept;
  /// Takes over `other`'s rows; `other` becomes empty.
  CowRows(CowRows&& other) noexcept : top_(other.top_) { other.top_ = nullptr; }
  /// Shares `other`'s rows (no copy until a write).
  CowRows& operator=(const CowRows& other) noexcept;
  /// Takes over `other`'s rows; `other` becomes empty.
  CowRows& operator=(CowRows&& other) noexcept;
  ~CowRows();

  /// Whether there are no rows.
  [[nodiscard]] bool empty() const noexcept { return top_ == nullptr; }
  /// The number of rows.
  [[nodiscard]] std::int64_t num_rows() const noexcept { return top_ ? top_->num_rows : 0; }
  /// The number of counts per row.
  [[nodiscard]] int row_length() const noexcept { return top_ ? top_->row_length : 0; }

  /// Counts of row r (no bounds check in release builds).
  [[nodiscard]] const double* row_data(std::int64_t r) const noexcept { return row_ptr(r)->data(); }
  /// Row r.
  [[nodiscard]] std::span<const double> row(std::int64_t r) const noexcept {
    const detail::CountRow* p = row_ptr(r);
    return {p->data(), static_cast<std::size_t>(p->length)};
  }
  /// The count (r, column).
  [[nodiscard]] double count(std::int64_t r, int column) const noexcept {
    return row_ptr(r)->data()[column];
  }
  /// The total of row r.
  [[nodiscard]] double total(std::int64_t r) const noexcept { return row_ptr(r)->total; }
  /// A column of row r drawn in proportion to its counts (uniformly when the total is not
  /// positive): bn::sample_cell(row_data(r), row_length(), total(r), rng) bit for bit, with the
  /// scan started at the row's first possibly non-zero column (the zeros before it add nothing
  /// to the partial sums). No allocation.
  [[nodiscard]] int sample(std::int64_t r, bn::Rng& rng) const noexcept {
    const detail::CountRow* p = row_ptr(r);
    const double* data = p->data();
    // Short rows are scanned whole (without a branch on where the hit is, see bn::pick_cell):
    // skipping their leading zeros would cost a branch on the row.
    const int first = p->first;
    if (p->length <= kShortRow || first == 0 || !(p->total > 0.0)) {
      return bn::sample_cell(data, p->length, p->total, rng);
    }
    const int v = bn::pick_cell(data + first, p->length - first, rng.uniform() * p->total);
    // pick_cell's fallback when no cell is positive is its first cell; the whole row's is 0.
    return v == 0 && !(data[first] > 0.0) ? 0 : v + first;
  }

  /// Adds `amount` to count (r, column) and to the row total, cloning shared parts first.
  void add(std::int64_t r, int column, double amount = 1.0);
  /// Replaces row r (values >= 0 and finite; size row_length()), cloning shared parts first.
  void set_row(std::int64_t r, std::span<const double> counts);

  /// In-place access for simulations; see the header comment for when this is sound.
  [[nodiscard]] double* mutable_row_for_simulation(std::int64_t r) const noexcept {
    return row_ptr(r)->data();
  }
  /// The total of row r, in place (see mutable_row_for_simulation).
  [[nodiscard]] double& mutable_total_for_simulation(std::int64_t r) const noexcept {
    return row_ptr(r)->total;
  }

  /// True when row r of this and `other` is the same stored row.
  [[nodiscard]] bool shares_row(const CowRows& other, std::int64_t r) const noexcept {
    return row_ptr(r) == other.row_ptr(r);
  }

  /// The memory of several tables, every shared part counted once.
  [[nodiscard]] static CountMemory memory(std::span<const CowRows* const> tables);

 private:
  [[nodiscard]] detail::CountRow* row_ptr(std::int64_t r) const noexcept {
    return top_->pages[static_cast<std::size_t>(r >> detail::kRowPageBits)]
        ->rows[r & (detail::kRowPageSize - 1)];
  }
  // Makes the top, page and row on the path to r owned by this table alone; returns the row.
  detail::CountRow* unique_row(std::int64_t r);

  detail::RowTop* top_ = nullptr;
};

/// The tabular counts of a problem too large to hold: thrown before anything is allocated.
class TabularTooLarge : public InvalidArgument {
 public:
  using InvalidArgument::InvalidArgument;
};

/// The default bound of check_tabular_counts_fit: 4 GiB for ONE copy of the counts.
inline constexpr double kMaxTabularCountBytes = 4.0 * 1024 * 1024 * 1024;

/// The bytes ONE copy of the tabular counts of |S| = num_states, |A|, |O| takes as TabularCounts
/// stores them: |S| |A| transition rows of |S| counts and |A| |S| observation rows of |O|
/// counts, each row with its header, plus the page tables. A double, so it never overflows.
[[nodiscard]] double tabular_counts_bytes(std::int64_t num_states, std::int64_t num_actions,
                                          std::int64_t num_observations) noexcept;

/// Throws TabularTooLarge naming |S|, |A|, |O|, the estimated bytes and the bound when
/// tabular_counts_bytes exceeds `max_bytes`, or the sizes exceed the int range of TabularCounts.
/// Cheap (no allocation); TabularCounts' constructor calls it, and so does whoever is about to
/// build a tabular prior for such counts (the prior alone can be large).
void check_tabular_counts_fit(std::int64_t num_states, std::int64_t num_actions,
                              std::int64_t num_observations,
                              double max_bytes = kMaxTabularCountBytes);

/// The counts of a tabular BA-POMDP: transition rows (s, a) over s' and observation rows (a, s')
/// over o, both copy-on-write.
class TabularCounts {
 public:
  TabularCounts() = default;
  /// All counts `fill`. Throws InvalidArgument on non-positive sizes, TabularTooLarge (before
  /// allocating) when check_tabular_counts_fit refuses the sizes.
  TabularCounts(int num_states, int num_actions, int num_observations, double fill = 0.0);

  /// The number of flat states.
  [[nodiscard]] int num_states() const noexcept { return num_states_; }
  /// The number of actions.
  [[nodiscard]] int num_actions() const noexcept { return num_actions_; }
  /// The number of observations.
  [[nodiscard]] int num_observations() const noexcept { return num_observations_; }

  /// The row of the transition counts of (s, a).
  [[nodiscard]] std::int64_t transition_row(int s, int a) const noexcept {
    return static_cast<std::int64_t>(s) * num_actions_ + a;
  }
  /// The row of the observation counts of (a, s').
  [[nodiscard]] std::int64_t observation_row(int a, int s_next) const noexcept {
    return static_cast<std::int64_t>(a) * num_states_ + s_next;
  }

  /// The transition counts: row (s, a), column s'.
  [[nodiscard]] const CowRows& transitions() const noexcept { return transitions_; }
  /// The observation counts: row (a, s'), column o.
  [[nodiscard]] const CowRows& observations() const noexcept { return observations_; }

  /// The count of (s, a, s').
  [[nodiscard]] double transition_count(int s, int a, int s_next) const noexcept {
    return transitions_.count(transition_row(s, a), s_next);
  }
  /// The count of (a, s', o).
  [[nodiscard]] double observation_count(int a, int s_next, int o) const noexcept {
    return observations_.count(observation_row(a, s_next), o);
  }
  /// The total of row (s, a).
  [[nodiscard]] double transition_total(int s, int a) const noexcept {
    return transitions_.total(transition_row(s, a));
  }
  /// The total of row (a, s').
  [[nodiscard]] double observation_total(int a, int s_next) const noexcept {
    return observations_.total(observation_row(a, s_next));
  }
  /// Expected probabilities (count / row total; a row with total 0 is uniform).
  [[nodiscard]] double transition_probability(int s, int a, int s_next) const noexcept;
  /// The expected P(o | a, s') (uniform when the row total is 0).
  [[nodiscard]] double observation_probability(int a, int s_next, int o) const noexcept;

  /// Adds `amount` to the count of (s, a, s').
  void add_transition(int s, int a, int s_next, double amount = 1.0) {
    transitions_.add(transition_row(s, a), s_next, amount);
  }
  /// Adds `amount` to the count of (a, s', o).
  void add_observation(int a, int s_next, int o, double amount = 1.0) {
    observations_.add(observation_row(a, s_next), o, amount);
  }
  /// Replace one row (size num_states() / num_observations(); values >= 0, finite).
  void set_transition_row(int s, int a, std::span<const double> counts) {
    transitions_.set_row(transition_row(s, a), counts);
  }
  /// Replaces the row (a, s') (size num_observations(); values >= 0, finite).
  void set_observation_row(int a, int s_next, std::span<const double> counts) {
    observations_.set_row(observation_row(a, s_next), counts);
  }

  /// Bytes of ONE dense copy of both tables (counts and row totals): the unit of the memory test.
  [[nodiscard]] std::size_t dense_bytes() const noexcept;

  /// Memory of many particles' counts, shared parts counted once.
  [[nodiscard]] static CountMemory memory(std::span<const TabularCounts* const> counts);

 private:
  int num_states_ = 0;
  int num_actions_ = 0;
  int num_observations_ = 0;
  CowRows transitions_;
  CowRows observations_;
};

}  // namespace fbrl::planning
