#include "fbrl/planning/tabular_counts.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <new>
#include <string>
#include <unordered_set>

#include "fbrl/bn/error.hpp"

namespace fbrl::planning {

namespace {

using detail::CountRow;
using detail::kRowPageSize;
using detail::RowPage;
using detail::RowTop;

CountRow* new_row(int length, double fill) {
  void* memory =
      ::operator new(sizeof(CountRow) + sizeof(double) * static_cast<std::size_t>(length));
  auto* row = new (memory) CountRow{};
  row->refs.store(1, std::memory_order_relaxed);
  row->length = length;
  std::fill_n(row->data(), length, fill);
  row->total = fill * length;
  row->first = 0;
  return row;
}

CountRow* clone_row(const CountRow& from) {
  void* memory =
      ::operator new(sizeof(CountRow) + sizeof(double) * static_cast<std::size_t>(from.length));
  auto* row = new (memory) CountRow{};
  row->refs.store(1, std::memory_order_relaxed);
  row->length = from.length;
  row->total = from.total;
  row->first = from.first;
  std::copy_n(from.data(), from.length, row->data());
  return row;
}

void retain(CountRow* row) noexcept { row->refs.fetch_add(1, std::memory_order_relaxed); }
void retain(RowPage* page) noexcept { page->refs.fetch_add(1, std::memory_order_relaxed); }
void retain(RowTop* top) noexcept { top->refs.fetch_add(1, std::memory_order_relaxed); }

void release(CountRow* row) noexcept {
  if (row != nullptr && row->refs.fetch_sub(1, std::memory_order_acq_rel) == 1) {
    row->~CountRow();
    ::operator delete(row);
  }
}

void release(RowPage* page) noexcept {
  if (page != nullptr && page->refs.fetch_sub(1, std::memory_order_acq_rel) == 1) {
    for (CountRow* row : page->rows) release(row);
    delete page;
  }
}

void release(RowTop* top) noexcept {
  if (top != nullptr && top->refs.fetch_sub(1, std::memory_order_acq_rel) == 1) {
    for (RowPage* page : top->pages) release(page);
    delete top;
  }
}

bool unique(const std::atomic<std::int32_t>& refs) noexcept {
  return refs.load(std::memory_order_acquire) == 1;
}

}  // namespace

CowRows::CowRows(std::int64_t num_rows, int row_length, double fill) {
  if (num_rows < 1 || row_length < 1) {
    throw InvalidArgument("CowRows: need num_rows >= 1 and row_length >= 1, got " +
                          std::to_string(num_rows) + " x " + std::to_string(row_length));
  }
  if (!(fill >= 0.0) || !std::isfinite(fill)) {
    throw InvalidArgument("CowRows: fill must be finite and >= 0, got " + std::to_string(fill));
  }
  auto* top = new RowTop{};
  top->refs.store(1, std::memory_order_relaxed);
  top->row_length = row_length;
  top->num_rows = num_rows;
  const std::int64_t num_pages = (num_rows + kRowPageSize - 1) / kRowPageSize;
  top->pages.assign(static_cast<std::size_t>(num_pages), nullptr);
  top_ = top;  // from here the destructor frees what was built if an allocation throws
  for (std::int64_t p = 0; p < num_pages; ++p) {
    auto* page = new RowPage{};
    page->refs.store(1, std::memory_order_relaxed);
    std::fill(std::begin(page->rows), std::end(page->rows), nullptr);
    top->pages[static_cast<std::size_t>(p)] = page;
    const std::int64_t end = std::min(kRowPageSize, num_rows - p * kRowPageSize);
    for (std::int64_t i = 0; i < end; ++i) page->rows[i] = new_row(row_length, fill);
    // Slots past num_rows in the last page stay null; row indices are < num_rows.
  }
}

CowRows::CowRows(const CowRows& other) noexcept : top_(other.top_) {
  if (top_ != nullptr) retain(top_);
}

CowRows& CowRows::operator=(const CowRows& other) noexcept {
  if (this != &other) {
    if (other.top_ != nullptr) retain(other.top_);
    release(top_);
    top_ = other.top_;
  }
  return *this;
}

CowRows& CowRows::operator=(CowRows&& other) noexcept {
  if (this != &other) {
    release(top_);
    top_ = other.top_;
    other.top_ = nullptr;
  }
  return *this;
}

CowRows::~CowRows() { release(top_); }

CountRow* CowRows::unique_row(std::int64_t r) {
  if (top_ == nullptr || r < 0 || r >= top_->num_rows) {
    throw InvalidArgument("CowRows: row " + std::to_string(r) + " out of range [0, " +
                          std::to_string(num_rows()) + ")");
  }
  if (!unique(top_->refs)) {
    auto* copy = new RowTop{};
    copy->refs.store(1, std::memory_order_relaxed);
    copy->row_length = top_->row_length;
    copy->num_rows = top_->num_rows;
    copy->pages = top_->pages;
    for (RowPage* page : copy->pages) retain(page);
    release(top_);
    top_ = copy;
  }
  RowPage*& page = top_->pages[static_cast<std::size_t>(r >> detail::kRowPageBits)];
  if (!unique(page->refs)) {
    auto* copy = new RowPage{};
    copy->refs.store(1, std::memory_order_relaxed);
    for (std::int64_t i = 0; i < kRowPageSize; ++i) {
      copy->rows[i] = page->rows[i];
      if (copy->rows[i] != nullptr) retain(copy->rows[i]);
    }
    release(page);
    page = copy;
  }
  CountRow*& row = page->rows[r & (kRowPageSize - 1)];
  if (!unique(row->refs)) {
    CountRow* copy = clone_row(*row);
    release(row);
    row = copy;
  }
  return row;
}

void CowRows::add(std::int64_t r, int column, double amount) {
  CountRow* row = unique_row(r);
  if (column < 0 || column >= row->length) {
    throw InvalidArgument("CowRows::add: column " + std::to_string(column) + " out of range [0, " +
                          std::to_string(row->length) + ")");
  }
  row->data()[column] += amount;
  row->total += amount;
  if (column < row->first && row->data()[column] != 0.0) row->first = column;
}

void CowRows::set_row(std::int64_t r, std::span<const double> counts) {
  if (top_ == nullptr || counts.size() != static_cast<std::size_t>(top_->row_length)) {
    throw InvalidArgument("CowRows::set_row: row " + std::to_string(r) + " needs " +
                          std::to_string(row_length()) + " counts, got " +
                          std::to_string(counts.size()));
  }
  double total = 0.0;
  for (std::size_t i = 0; i < counts.size(); ++i) {
    if (!(counts[i] >= 0.0) || !std::isfinite(counts[i])) {
      throw InvalidArgument("CowRows::set_row: row " + std::to_string(r) + " column " +
                            std::to_string(i) + " has count " + std::to_string(counts[i]) +
                            " (counts must be finite and >= 0)");
    }
    total += counts[i];
  }
  CountRow* row = unique_row(r);
  std::copy(counts.begin(), counts.end(), row->data());
  row->total = total;
  const auto nonzero =
      std::find_if(counts.begin(), counts.end(), [](double c) { return c != 0.0; });
  row->first = nonzero == counts.end() ? 0 : static_cast<std::int32_t>(nonzero - counts.begin());
}

CountMemory CowRows::memory(std::span<const CowRows* const> tables) {
  CountMemory m;
  std::unordered_set<const void*> seen;
  std::unordered_set<const void*> dense_seen;
  for (const CowRows* table : tables) {
    if (table == nullptr || table->top_ == nullptr) continue;
    const RowTop* top = table->top_;
    if (!seen.insert(top).second) continue;
    ++m.tables;
    m.bytes += sizeof(RowTop) + top->pages.capacity() * sizeof(RowPage*);
    for (const RowPage* page : top->pages) {
      if (!seen.insert(page).second) continue;
      ++m.pages;
      m.bytes += sizeof(RowPage);
      for (const CountRow* row : page->rows) {
        if (row == nullptr || !seen.insert(row).second) continue;
        ++m.rows;
        m.bytes += sizeof(CountRow) + sizeof(double) * static_cast<std::size_t>(row->length);
      }
    }
  }
  // One dense copy of the first table (counts plus one total per row).
  for (const CowRows* table : tables) {
    if (table != nullptr && table->top_ != nullptr) {
      m.dense_bytes = static_cast<std::size_t>(table->num_rows()) *
                      (static_cast<std::size_t>(table->row_length()) + 1) * sizeof(double);
      break;
    }
  }
  return m;
}

double tabular_counts_bytes(std::int64_t num_states, std::int64_t num_actions,
                            std::int64_t num_observations) noexcept {
  auto table = [](double rows, double length) {
    return rows * (static_cast<double>(sizeof(CountRow)) + length * sizeof(double)) +
           std::ceil(rows / kRowPageSize) * static_cast<double>(sizeof(RowPage)) +
           static_cast<double>(sizeof(RowTop));
  };
  const auto s = static_cast<double>(num_states);
  const auto a = static_cast<double>(num_actions);
  const auto o = static_cast<double>(num_observations);
  return table(s * a, s) + table(a * s, o);
}

void check_tabular_counts_fit(std::int64_t num_states, std::int64_t num_actions,
                              std::int64_t num_observations, double max_bytes) {
  const double bytes = tabular_counts_bytes(num_states, num_actions, num_observations);
  constexpr auto int_max = static_cast<double>(std::numeric_limits<int>::max());
  const bool fits_int = static_cast<double>(num_states) <= int_max &&
                        static_cast<double>(num_actions) <= int_max &&
                        static_cast<double>(num_observations) <= int_max;
  if (bytes <= max_bytes && fits_int) return;
  auto gib = [](double b) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.3g GiB", b / (1024.0 * 1024.0 * 1024.0));
    return std::string(buffer);
  };
  throw TabularTooLarge("the tabular counts of " + std::to_string(num_states) + " states, " +
                        std::to_string(num_actions) + " actions and " +
                        std::to_string(num_observations) + " observations need " + gib(bytes) +
                        " per copy (|S| x |A| rows of |S| counts), above the " + "limit of " +
                        gib(max_bytes) + ": the tabular BA-POMDP cannot hold this problem");
}

TabularCounts::TabularCounts(int num_states, int num_actions, int num_observations, double fill)
    : num_states_(num_states), num_actions_(num_actions), num_observations_(num_observations) {
  if (num_states < 1 || num_actions < 1 || num_observations < 1) {
    throw InvalidArgument(
        "TabularCounts: sizes must be >= 1, got |S| = " + std::to_string(num_states) +
        ", |A| = " + std::to_string(num_actions) + ", |O| = " + std::to_string(num_observations));
  }
  check_tabular_counts_fit(num_states, num_actions, num_observations);
  transitions_ = CowRows(static_cast<std::int64_t>(num_states) * num_actions, num_states, fill);
  observations_ =
      CowRows(static_cast<std::int64_t>(num_actions) * num_states, num_observations, fill);
}

double TabularCounts::transition_probability(int s, int a, int s_next) const noexcept {
  const std::int64_t r = transition_row(s, a);
  const double total = transitions_.total(r);
  if (!(total > 0.0)) return 1.0 / num_states_;
  return transitions_.count(r, s_next) / total;
}

double TabularCounts::observation_probability(int a, int s_next, int o) const noexcept {
  const std::int64_t r = observation_row(a, s_next);
  const double total = observations_.total(r);
  if (!(total > 0.0)) return 1.0 / num_observations_;
  return observations_.count(r, o) / total;
}

std::size_t TabularCounts::dense_bytes() const noexcept {
  const auto s = static_cast<std::size_t>(num_states_);
  const auto a = static_cast<std::size_t>(num_actions_);
  const auto o = static_cast<std::size_t>(num_observations_);
  return sizeof(double) * (s * a * (s + 1) + a * s * (o + 1));
}

CountMemory TabularCounts::memory(std::span<const TabularCounts* const> counts) {
  std::vector<const CowRows*> tables;
  tables.reserve(counts.size() * 2);
  std::size_t dense = 0;
  for (const TabularCounts* c : counts) {
    if (c == nullptr) continue;
    tables.push_back(&c->transitions_);
    tables.push_back(&c->observations_);
    dense = c->dense_bytes();
  }
  CountMemory m = CowRows::memory(tables);
  m.dense_bytes = dense;
  return m;
}

}  // namespace fbrl::planning
