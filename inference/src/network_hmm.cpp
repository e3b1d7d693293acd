#include "fbrl/inference/network_hmm.hpp"

#include <string>

#include "fbrl/bn/error.hpp"

namespace fbrl::inference {

NetworkHmmBuilder::NetworkHmmBuilder(std::span<const int> state_cardinalities)
    : cards_(state_cardinalities.begin(), state_cardinalities.end()),
      enumerator_(state_cardinalities) {
  const std::size_t f = cards_.size();
  order_.resize(f);
  for (std::size_t i = 0; i < f; ++i) order_[i] = static_cast<int>(i);
  current_.assign(f, 0);
  scratch_offset_.resize(f + 1, 0);
  for (std::size_t i = 0; i < f; ++i) {
    scratch_offset_[i + 1] = scratch_offset_[i] + static_cast<std::size_t>(cards_[i]);
  }
  scratch_.assign(scratch_offset_[f], 0.0);
}

void NetworkHmmBuilder::check_layout(const fbrl::bn::Network& network,
                                     bool need_observations) const {
  const auto& st = network.structure();
  const int f = num_features();
  if (st.num_inputs() != f || st.num_outputs() < f) {
    throw InvalidArgument("NetworkHmmBuilder: the network has " + std::to_string(st.num_inputs()) +
                          " inputs and " + std::to_string(st.num_outputs()) +
                          " outputs; the state space has " + std::to_string(f) +
                          " features (want F inputs, F state outputs first)");
  }
  for (int i = 0; i < f; ++i) {
    if (st.cardinality(i) != cards_[i] || st.cardinality(st.output_node(i)) != cards_[i]) {
      throw InvalidArgument("NetworkHmmBuilder: feature " + std::to_string(i) +
                            " has cardinality " + std::to_string(cards_[i]) +
                            " but the network's input/output has " +
                            std::to_string(st.cardinality(i)) + "/" +
                            std::to_string(st.cardinality(st.output_node(i))));
    }
    for (int p : st.parents(i)) {
      if (p >= 2 * f) {
        throw InvalidArgument("NetworkHmmBuilder: next-state output " + std::to_string(i) +
                              " has the observation node " + std::to_string(p) + " as a parent");
      }
    }
  }
  if (need_observations) {
    for (int j = f; j < st.num_outputs(); ++j) {
      for (int p : st.parents(j)) {
        if (st.is_input(p)) {
          throw InvalidArgument(
              "NetworkHmmBuilder: observation output " + std::to_string(j) +
              " has the input node " + std::to_string(p) +
              " as a parent; an emission row depends on s' only (use a kernel per (action, "
              "observation) instead)");
        }
      }
    }
  }
}

void NetworkHmmBuilder::prepare_order(const fbrl::bn::TwoSliceStructure& structure) {
  const int f = num_features();
  bool same = true;
  std::size_t k = 0;
  for (int j : structure.topological_order()) {
    if (j >= f) continue;
    if (order_[k] != j) same = false;
    order_[k++] = j;
  }
  if (!same) enumerator_ = FactoredSuccessorEnumerator(cards_, order_);
  values_.resize(static_cast<std::size_t>(structure.num_nodes()), 0);
}

void NetworkHmmBuilder::build_kernel(const fbrl::bn::Network& network, SparseKernel& kernel,
                                     std::span<const char> rows) {
  check_layout(network, false);
  prepare_order(network.structure());
  const auto& st = network.structure();
  const int f = num_features();
  build_factored_kernel(
      kernel, enumerator_, current_,
      [&](std::span<const int> cur, int feature, std::span<const int> next) {
        for (int i = 0; i < f; ++i) {
          values_[i] = cur[i];
          values_[f + i] = next[i];
        }
        return expected_row(network.table(feature), feature, st.parent_config(feature, values_));
      },
      rows);
}

void NetworkHmmBuilder::fill_emission(const fbrl::bn::Network& network,
                                      std::span<const int> observation, std::span<double> out) {
  check_layout(network, true);
  const auto& st = network.structure();
  const int f = num_features();
  const int num_obs = st.num_outputs() - f;
  if (observation.size() != static_cast<std::size_t>(num_obs)) {
    throw InvalidArgument(
        "NetworkHmmBuilder::fill_emission: " + std::to_string(observation.size()) +
        " observation values for " + std::to_string(num_obs) + " observation outputs");
  }
  if (out.size() != static_cast<std::size_t>(num_states())) {
    throw InvalidArgument("NetworkHmmBuilder::fill_emission: the output has " +
                          std::to_string(out.size()) + " entries for " +
                          std::to_string(num_states()) + " states");
  }
  values_.resize(static_cast<std::size_t>(st.num_nodes()), 0);
  for (int k = 0; k < num_obs; ++k) {
    const int card = st.cardinality(st.output_node(f + k));
    if (observation[k] < 0 || observation[k] >= card) {
      throw InvalidArgument("NetworkHmmBuilder::fill_emission: observation value " +
                            std::to_string(observation[k]) + " of output " + std::to_string(f + k) +
                            " is outside 0.." + std::to_string(card - 1));
    }
    values_[2 * f + k] = observation[k];
  }
  for (int i = 0; i < f; ++i) values_[f + i] = 0;
  for (std::size_t s = 0; s < out.size(); ++s) {
    double p = 1.0;
    for (int k = 0; k < num_obs; ++k) {
      const int j = f + k;
      p *= network.table(j).expected(st.parent_config(j, values_), observation[k]);
    }
    out[s] = p;
    for (int g = f - 1; g >= 0; --g) {  // next s' (last feature fastest)
      if (++values_[f + g] < cards_[g]) break;
      values_[f + g] = 0;
    }
  }
}

}  // namespace fbrl::inference
