#include "fbrl/bn/statistics.hpp"

#include <algorithm>
#include <limits>
#include <string>

#include "fbrl/bn/error.hpp"

namespace fbrl::bn {

SufficientStatistics::SufficientStatistics(const Dataset& data)
    : rows_(data.num_rows()),
      cards_(data.space.cardinalities().begin(), data.space.cardinalities().end()) {
  const auto w = static_cast<std::int64_t>(cards_.size());
  columns_.resize(static_cast<std::size_t>(w * rows_));
  for (std::int64_t r = 0; r < rows_; ++r) {
    const auto row = data.row(r);
    for (std::int64_t c = 0; c < w; ++c) columns_[c * rows_ + r] = row[c];
  }
  scratch_.resize(static_cast<std::size_t>(rows_));
}

void SufficientStatistics::check_family(int node, std::span<const int> parents) const {
  const int n = num_columns();
  if (node < 0 || node >= n) {
    throw InvalidArgument("node " + std::to_string(node) + " is not a column (the data has " +
                          std::to_string(n) + ")");
  }
  for (int p : parents) {
    if (p < 0 || p >= n) {
      throw InvalidArgument("parent " + std::to_string(p) + " is not a column (the data has " +
                            std::to_string(n) + ")");
    }
    if (p == node) throw InvalidArgument("node " + std::to_string(node) + " is its own parent");
  }
}

int SufficientStatistics::num_configs(std::span<const int> parents) const {
  std::int64_t q = 1;
  for (int p : parents) {
    q *= cards_[p];
    if (q > std::numeric_limits<int>::max()) {
      throw InvalidArgument("too many parent configurations");
    }
  }
  return static_cast<int>(q);
}

namespace {

// histogram[bin(r)] += 1 for every row. Small histograms are counted into four interleaved copies
// so that consecutive rows falling into the same bin do not wait on each other's increment.
template <class Bin>
void accumulate(std::int64_t n, std::span<std::int32_t> histogram, Bin bin) {
  constexpr std::size_t kSmall = 256;
  const std::size_t size = histogram.size();
  if (size > kSmall || n < 64) {
    for (std::int64_t r = 0; r < n; ++r) ++histogram[bin(r)];
    return;
  }
  std::int32_t copies[4 * kSmall];
  std::fill(copies, copies + 4 * size, 0);
  std::int32_t* h0 = copies;
  std::int32_t* h1 = copies + size;
  std::int32_t* h2 = copies + 2 * size;
  std::int32_t* h3 = copies + 3 * size;
  std::int64_t r = 0;
  for (; r + 4 <= n; r += 4) {
    ++h0[bin(r)];
    ++h1[bin(r + 1)];
    ++h2[bin(r + 2)];
    ++h3[bin(r + 3)];
  }
  for (; r < n; ++r) ++h0[bin(r)];
  for (std::size_t i = 0; i < size; ++i) histogram[i] = h0[i] + h1[i] + h2[i] + h3[i];
}

}  // namespace

void SufficientStatistics::count_histogram(int node, std::span<const int> parents,
                                           std::span<std::int32_t> histogram) {
  std::fill(histogram.begin(), histogram.end(), 0);
  const std::int64_t n = rows_;
  const std::int32_t* child = columns_.data() + node * n;
  if (parents.empty()) {
    accumulate(n, histogram, [child](std::int64_t r) { return child[r]; });
    return;
  }
  std::int32_t* idx = scratch_.data();
  {
    const std::int32_t* col = columns_.data() + parents[0] * n;
    for (std::int64_t r = 0; r < n; ++r) idx[r] = col[r];
  }
  for (std::size_t k = 1; k < parents.size(); ++k) {
    const std::int32_t* col = columns_.data() + parents[k] * n;
    const std::int32_t card = cards_[parents[k]];
    for (std::int64_t r = 0; r < n; ++r) idx[r] = idx[r] * card + col[r];
  }
  const std::int32_t k = cards_[node];
  accumulate(n, histogram, [idx, k, child](std::int64_t r) { return idx[r] * k + child[r]; });
}

void SufficientStatistics::count(int node, std::span<const int> parents, CountTable& out) {
  check_family(node, parents);
  const int q = num_configs(parents);
  const int k = cards_[node];
  if (out.num_configs() != q || out.cardinality() != k) out = CountTable(q, k);
  hist_scratch_.resize(static_cast<std::size_t>(q) * k);
  count_histogram(node, parents, hist_scratch_);
  std::vector<double> row(k);
  for (int e = 0; e < q; ++e) {
    for (int v = 0; v < k; ++v) row[v] = hist_scratch_[static_cast<std::size_t>(e) * k + v];
    out.set_row(e, row);
  }
}

const CountTable& SufficientStatistics::family(int node, std::span<const int> parents) {
  auto it = cache_.find(FamilyView{node, parents});
  if (it != cache_.end()) return *it->second;
  auto table = std::make_unique<CountTable>();
  count(node, parents, *table);
  auto [pos, inserted] = cache_.emplace(
      FamilyKey{node, std::vector<int>(parents.begin(), parents.end())}, std::move(table));
  return *pos->second;
}

}  // namespace fbrl::bn
