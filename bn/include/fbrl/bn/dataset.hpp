// A dataset of complete assignments: one row per sample, one column per variable of `space`.
//
// For a 2-slice network the columns are the network's nodes (inputs, then outputs), so a row is a
// full transition; for a static network they are its variables.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "fbrl/bn/space.hpp"

namespace fbrl::bn {

/// A dataset of complete assignments (see the file comment).
struct Dataset {
  /// The columns.
  FactoredSpace space;
  /// The values, row-major: row i is values[i * num_columns(), (i + 1) * num_columns()).
  std::vector<int> values;

  Dataset() = default;
  /// An empty dataset with the columns of `s`.
  explicit Dataset(FactoredSpace s) : space(std::move(s)) {}

  /// The number of columns (variables of `space`).
  [[nodiscard]] int num_columns() const { return space.num_variables(); }
  /// The number of rows (samples).
  [[nodiscard]] std::int64_t num_rows() const {
    return space.num_variables() == 0
               ? 0
               : static_cast<std::int64_t>(values.size()) / space.num_variables();
  }
  /// Row `i`: num_columns() values, one per column, each in [0, cardinality).
  [[nodiscard]] std::span<const int> row(std::int64_t i) const {
    const auto w = static_cast<std::size_t>(space.num_variables());
    return {values.data() + static_cast<std::size_t>(i) * w, w};
  }
  /// Appends a row. Throws InvalidArgument when the width is not num_columns() or a value is
  /// outside its column's range (naming the column).
  void add_row(std::span<const int> row);
};

}  // namespace fbrl::bn
