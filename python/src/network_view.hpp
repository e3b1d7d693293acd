// fbrl.bn.Network: a bn::Network with named nodes and states. A static Bayes net (a BIF file)
// has no inputs; a domain's per-action 2-slice network has the state features at t as inputs,
// then the features at t+1 and the observation features as outputs.
#pragma once

#include <string>

#include "common.hpp"
#include "fbrl/bn/io.hpp"

namespace fbrl::python {

struct NetworkView {
  std::string name;
  bn::FactoredSpace nodes;  ///< every node, inputs first
  bn::Network network;

  static NetworkView from(bn::BayesNet net) {
    return {std::move(net.name), std::move(net.space), std::move(net.network)};
  }
  /// A network from Python values: variables [(name, cardinality or [state names])], inputs
  /// first; parents {node: [parents]} (names or indices; None: no edges); cpts {node: array of
  /// shape (parent cardinalities..., cardinality)} for every non-input node (probabilities or
  /// counts: each row is read normalised). InvalidArgument naming the node on any mismatch.
  static NetworkView from_arrays(const py::sequence& variables, const py::object& cpts,
                                 const py::object& parents, std::int64_t num_inputs,
                                 const std::string& name);
  /// The static network as a bn::BayesNet (InvalidArgument when it has inputs).
  [[nodiscard]] bn::BayesNet bayes_net() const;
};

void register_network(py::module_& m);

}  // namespace fbrl::python
