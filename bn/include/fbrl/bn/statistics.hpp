// Sufficient statistics of a dataset of complete assignments.
//
// For a family (node X, parent set Pa) the sufficient statistics are the counts
// N[e, v] = #{rows with Pa = e and X = v}, where e is the mixed-radix parent configuration
// (first parent most significant, as in TwoSliceStructure). `SufficientStatistics` keeps a
// column-major copy of the data for fast counting and caches the count table of every family it
// has been asked for.
//
// Not thread-safe (it owns scratch space and a cache): use one object per thread or chain.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <unordered_map>
#include <vector>

#include "fbrl/bn/dataset.hpp"
#include "fbrl/bn/table.hpp"

namespace fbrl::bn {

/// A family key that can be looked up without allocating: (node, sorted parents).
struct FamilyView {
  /// The child's column.
  int node;
  /// Its parents' columns, sorted.
  std::span<const int> parents;
};

/// Owning family key.
struct FamilyKey {
  /// The child's column.
  int node = 0;
  /// Its parents' columns, sorted.
  std::vector<int> parents;
};

/// Transparent hash / equality for maps keyed by FamilyKey and probed with FamilyView.
struct FamilyHash {
  /// Lets maps keyed by FamilyKey be probed with a FamilyView.
  using is_transparent = void;
  /// Hash of a family view.
  [[nodiscard]] std::size_t operator()(const FamilyView& f) const noexcept {
    std::uint64_t h = 0x9e3779b97f4a7c15ULL ^ static_cast<std::uint64_t>(f.node);
    for (int p : f.parents) {
      h ^= static_cast<std::uint64_t>(p) + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
    }
    return static_cast<std::size_t>(h);
  }
  /// Hash of a family key (equal to that of its view).
  [[nodiscard]] std::size_t operator()(const FamilyKey& f) const noexcept {
    return (*this)(FamilyView{f.node, f.parents});
  }
};
/// Transparent equality of FamilyKey and FamilyView, in any combination.
struct FamilyEqual {
  /// Lets maps keyed by FamilyKey be probed with a FamilyView.
  using is_transparent = void;
  /// The view of a key.
  static FamilyView view(const FamilyKey& k) { return {k.node, k.parents}; }
  /// A view, unchanged.
  static FamilyView view(const FamilyView& v) { return v; }
  /// Same child and same parents.
  template <class A, class B>
  [[nodiscard]] bool operator()(const A& a, const B& b) const noexcept {
    const FamilyView x = view(a), y = view(b);
    return x.node == y.node &&
           std::equal(x.parents.begin(), x.parents.end(), y.parents.begin(), y.parents.end());
  }
};

/// The counts of a dataset by family, computed from column-major data and cached per family.
class SufficientStatistics {
 public:
  /// Copies `data` into column-major form. Columns are the dataset's variables (node ids).
  explicit SufficientStatistics(const Dataset& data);

  /// The number of columns (node ids).
  [[nodiscard]] int num_columns() const { return static_cast<int>(cards_.size()); }
  /// The number of rows of the data.
  [[nodiscard]] std::int64_t num_rows() const { return rows_; }
  /// The cardinality of column `column`.
  [[nodiscard]] int cardinality(int column) const { return cards_[column]; }
  /// The cardinalities of every column.
  [[nodiscard]] std::span<const int> cardinalities() const { return cards_; }

  /// Number of parent configurations of `parents` (InvalidArgument when it does not fit in int).
  [[nodiscard]] int num_configs(std::span<const int> parents) const;
  /// Counts of `node` under `parents` (sorted or not: the order given is the digit order) into
  /// `out`, which is resized to num_configs(parents) x cardinality(node) if needed. InvalidArgument
  /// on an unknown column or a node among its parents.
  void count(int node, std::span<const int> parents, CountTable& out);
  /// Integer counts into `histogram` (size num_configs * cardinality(node), row-major
  /// [config][value]); the caller has validated the family. Allocation-free once warm.
  void count_histogram(int node, std::span<const int> parents, std::span<std::int32_t> histogram);
  /// The cached counts of a family with sorted parents (computed on first use). The reference
  /// stays valid until clear_cache().
  const CountTable& family(int node, std::span<const int> parents);
  /// The number of families whose counts are cached.
  [[nodiscard]] std::size_t cache_size() const { return cache_.size(); }
  /// Forgets every cached family (invalidates the references family() returned).
  void clear_cache() { cache_.clear(); }

  /// Throws InvalidArgument unless node and parents are distinct valid columns.
  void check_family(int node, std::span<const int> parents) const;

 private:
  std::int64_t rows_ = 0;
  std::vector<int> cards_;
  std::vector<std::int32_t> columns_;  // column-major: columns_[c * rows_ + r]
  std::vector<std::int32_t> scratch_;  // one configuration index per row
  std::vector<std::int32_t> hist_scratch_;
  std::unordered_map<FamilyKey, std::unique_ptr<CountTable>, FamilyHash, FamilyEqual> cache_;
};

}  // namespace fbrl::bn
