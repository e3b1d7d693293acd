#include "fbrl/bn/space.hpp"

#include <cassert>
#include <charconv>
#include <limits>
#include <unordered_set>

#include "fbrl/bn/error.hpp"

namespace fbrl::bn {

int Variable::state_index(std::string_view s) const {
  if (states.empty()) {
    int v = -1;
    const auto* end = s.data() + s.size();
    auto [ptr, ec] = std::from_chars(s.data(), end, v);
    if (ec == std::errc() && ptr == end && !s.empty() && v >= 0 && v < cardinality) return v;
  } else {
    for (std::size_t i = 0; i < states.size(); ++i) {
      if (states[i] == s) return static_cast<int>(i);
    }
  }
  throw InvalidArgument("variable '" + name + "' has no state '" + std::string(s) + "'");
}

std::string Variable::state_name(int v) const {
  if (v < 0 || v >= cardinality) {
    throw InvalidArgument("variable '" + name + "' has no value " + std::to_string(v) +
                          " (cardinality " + std::to_string(cardinality) + ")");
  }
  return states.empty() ? std::to_string(v) : states[v];
}

FactoredSpace::FactoredSpace(std::vector<Variable> variables) : variables_(std::move(variables)) {
  std::unordered_set<std::string_view> names;
  for (const auto& var : variables_) {
    if (var.name.empty()) throw InvalidArgument("a variable has an empty name");
    if (var.cardinality < 1) {
      throw InvalidArgument("variable '" + var.name + "' has cardinality " +
                            std::to_string(var.cardinality) + " (must be >= 1)");
    }
    if (!var.states.empty()) {
      if (static_cast<int>(var.states.size()) != var.cardinality) {
        throw InvalidArgument("variable '" + var.name + "' has cardinality " +
                              std::to_string(var.cardinality) + " but " +
                              std::to_string(var.states.size()) + " state names");
      }
      std::unordered_set<std::string_view> states;
      for (const auto& s : var.states) {
        if (!states.insert(s).second) {
          throw InvalidArgument("variable '" + var.name + "' has state '" + s + "' twice");
        }
      }
    }
    if (!names.insert(var.name).second) {
      throw InvalidArgument("variable name '" + var.name + "' is used twice");
    }
    cards_.push_back(var.cardinality);
  }
  strides_.assign(cards_.size(), 1);
  size_ = 1;
  for (int i = static_cast<int>(cards_.size()) - 1; i >= 0; --i) {
    strides_[i] = size_;
    if (size_ > std::numeric_limits<std::int64_t>::max() / cards_[i]) {
      size_ = -1;
      break;
    }
    size_ *= cards_[i];
  }
}

FactoredSpace FactoredSpace::from_cardinalities(std::span<const int> cards,
                                                std::string_view prefix) {
  std::vector<Variable> vars;
  vars.reserve(cards.size());
  for (std::size_t i = 0; i < cards.size(); ++i) {
    vars.push_back(Variable{std::string(prefix) + std::to_string(i), cards[i], {}});
  }
  return FactoredSpace(std::move(vars));
}

std::int64_t FactoredSpace::size() const {
  if (size_ < 0) throw InvalidArgument("factored space size overflows a 64-bit integer");
  return size_;
}

std::int64_t FactoredSpace::encode(std::span<const int> values) const {
  assert(values.size() == cards_.size());
  std::int64_t index = 0;
  for (std::size_t i = 0; i < cards_.size(); ++i) {
    assert(values[i] >= 0 && values[i] < cards_[i]);
    index += values[i] * strides_[i];
  }
  return index;
}

void FactoredSpace::decode(std::int64_t index, std::span<int> values) const {
  assert(values.size() == cards_.size());
  for (int i = static_cast<int>(cards_.size()) - 1; i >= 0; --i) {
    values[i] = static_cast<int>(index % cards_[i]);
    index /= cards_[i];
  }
}

int FactoredSpace::find(std::string_view name) const noexcept {
  for (std::size_t i = 0; i < variables_.size(); ++i) {
    if (variables_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

int FactoredSpace::index_of(std::string_view name) const {
  const int i = find(name);
  if (i < 0) throw InvalidArgument("unknown variable '" + std::string(name) + "'");
  return i;
}

}  // namespace fbrl::bn
