#include "fbrl/bn/network.hpp"

#include <cmath>
#include <string>

#include "fbrl/bn/error.hpp"

namespace fbrl::bn {

Network::Network(TwoSliceStructure structure, double fill) : structure_(std::move(structure)) {
  tables_.reserve(structure_.num_outputs());
  for (int j = 0; j < structure_.num_outputs(); ++j) {
    tables_.emplace_back(structure_.num_parent_configs(j),
                         structure_.cardinality(structure_.output_node(j)), fill);
  }
}

void Network::set_parents(int output, std::vector<int> parents, double fill) {
  structure_.set_parents(output, std::move(parents));
  tables_[output] = CountTable(structure_.num_parent_configs(output),
                               structure_.cardinality(structure_.output_node(output)), fill);
}

double Network::probability(std::span<const int> values) const {
  const int num_inputs = structure_.num_inputs();
  double p = 1.0;
  for (int j = 0; j < structure_.num_outputs(); ++j) {
    p *= tables_[j].expected(structure_.parent_config(j, values), values[num_inputs + j]);
  }
  return p;
}

double Network::log_probability(std::span<const int> values) const {
  const int num_inputs = structure_.num_inputs();
  double lp = 0.0;
  for (int j = 0; j < structure_.num_outputs(); ++j) {
    lp += tables_[j].log_expected(structure_.parent_config(j, values), values[num_inputs + j]);
  }
  return lp;
}

void Network::add_counts(std::span<const int> values, double amount) {
  const int num_inputs = structure_.num_inputs();
  for (int j = 0; j < structure_.num_outputs(); ++j) {
    tables_[j].add(structure_.parent_config(j, values), values[num_inputs + j], amount);
  }
}

void Network::validate_probabilities(double tol) const {
  for (int j = 0; j < structure_.num_outputs(); ++j) {
    const CountTable& t = tables_[j];
    for (int c = 0; c < t.num_configs(); ++c) {
      double sum = 0.0;
      for (double p : t.row(c)) {
        if (!(p >= 0.0)) {
          throw InvalidArgument("output " + std::to_string(j) + ", parent configuration " +
                                std::to_string(c) + ": negative probability");
        }
        sum += p;
      }
      if (!(std::abs(sum - 1.0) <= tol)) {
        throw InvalidArgument("output " + std::to_string(j) + ", parent configuration " +
                              std::to_string(c) + ": probabilities sum to " + std::to_string(sum) +
                              ", not 1");
      }
    }
  }
}

}  // namespace fbrl::bn
