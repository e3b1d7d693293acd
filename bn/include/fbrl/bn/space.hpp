// Discrete variables and factored spaces.
//
// A `Variable` is a named discrete quantity with `cardinality` values 0..K-1 and, optionally, a
// name for each value (a "state"). A `FactoredSpace` is an ordered list of variables; its joint
// values are numbered in mixed radix with variable 0 the MOST significant digit, so for
// cardinalities (2, 3) the assignment (a, b) has flat index a * 3 + b.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace fbrl::bn {

/// One discrete variable: a name, a cardinality K >= 1 and optional state names.
struct Variable {
  /// The variable's name (unique within a space).
  std::string name;
  /// The number of values K (>= 1).
  int cardinality = 0;
  /// Names of the K states in order; empty means the states are called "0", "1", ..., "K-1".
  std::vector<std::string> states;

  /// The index of state `s`. With no state names, `s` must be a decimal integer in [0, K).
  /// Throws InvalidArgument naming the variable and the value when `s` is not a state.
  [[nodiscard]] int state_index(std::string_view s) const;
  /// The name of state `v` ("v" in decimal when there are no state names). Throws InvalidArgument
  /// when v is outside [0, K).
  [[nodiscard]] std::string state_name(int v) const;

  /// Same name, cardinality and state names.
  friend bool operator==(const Variable&, const Variable&) = default;
};

/// An ordered list of variables with mixed-radix encode/decode (variable 0 most significant).
class FactoredSpace {
 public:
  FactoredSpace() = default;
  /// Validates cardinality >= 1, non-empty unique names and, when given, exactly K distinct state
  /// names per variable. Throws InvalidArgument otherwise.
  explicit FactoredSpace(std::vector<Variable> variables);
  /// Variables named prefix0, prefix1, ... with the given cardinalities and no state names.
  [[nodiscard]] static FactoredSpace from_cardinalities(std::span<const int> cards,
                                                        std::string_view prefix = "x");

  /// The number of variables.
  [[nodiscard]] int num_variables() const { return static_cast<int>(variables_.size()); }
  /// Variable `i`.
  [[nodiscard]] const Variable& variable(int i) const { return variables_[i]; }
  /// All variables, in order.
  [[nodiscard]] std::span<const Variable> variables() const { return variables_; }
  /// The cardinality of variable `i`.
  [[nodiscard]] int cardinality(int i) const { return cards_[i]; }
  /// The cardinalities of all variables, in order.
  [[nodiscard]] std::span<const int> cardinalities() const { return cards_; }
  /// The number of joint values (product of cardinalities; 1 for an empty space). Throws
  /// InvalidArgument when the product does not fit in int64 (encode/decode are then unusable).
  [[nodiscard]] std::int64_t size() const;
  /// Flat index of a full assignment (values.size() == num_variables()). Range-checked in debug
  /// builds only.
  [[nodiscard]] std::int64_t encode(std::span<const int> values) const;
  /// The assignment with flat index `index` (values.size() == num_variables()).
  void decode(std::int64_t index, std::span<int> values) const;
  /// The position of the variable called `name`; throws InvalidArgument when there is none.
  [[nodiscard]] int index_of(std::string_view name) const;
  /// Like index_of but returns -1 when there is no such variable.
  [[nodiscard]] int find(std::string_view name) const noexcept;

  /// Same variables in the same order.
  friend bool operator==(const FactoredSpace& a, const FactoredSpace& b) {
    return a.variables_ == b.variables_;
  }

 private:
  std::vector<Variable> variables_;
  std::vector<int> cards_;
  std::vector<std::int64_t> strides_;  // strides_[i] = product of cards_[i+1..]
  std::int64_t size_ = 1;              // -1 when the product overflows
};

}  // namespace fbrl::bn
