// fbrl.bn.Network (see network_view.hpp).
#include <algorithm>
#include <limits>

#include "network_view.hpp"

namespace fbrl::python {
namespace {

int node_of(const NetworkView& n, const py::handle& node) {
  return node_index(n.nodes, node, "node");
}

int output_of(const NetworkView& n, const py::handle& node) {
  const int i = node_of(n, node);
  const int inputs = n.network.structure().num_inputs();
  if (i < inputs)
    throw InvalidArgument("node '" + n.nodes.variable(i).name +
                          "' is an input of the network: it has no CPT");
  return i - inputs;
}

}  // namespace

bn::BayesNet NetworkView::bayes_net() const {
  if (network.structure().num_inputs() != 0)
    throw InvalidArgument("a network with inputs (a 2-slice network) is not a static Bayes net");
  return {name, nodes, network};
}

void register_network(py::module_& m) {
  py::class_<NetworkView>(
      m, "Network",
      "A discrete Bayes net with named variables and states. Static networks (read_bif) have no "
      "inputs; a domain's transition network per action has the state features at t as inputs "
      "(no CPT) and the features at t+1 and the observation features as outputs. Nodes are "
      "addressed by index or name.")
      .def_readonly("name", &NetworkView::name, "The network's name.")
      .def_property_readonly(
          "variables",
          [](const NetworkView& n) {
            std::vector<std::string> out;
            for (const auto& v : n.nodes.variables()) out.push_back(v.name);
            return out;
          },
          "Node names, inputs first.")
      .def_property_readonly(
          "states",
          [](const NetworkView& n) {
            std::vector<std::vector<std::string>> out;
            for (const auto& v : n.nodes.variables()) {
              std::vector<std::string> s;
              for (int k = 0; k < v.cardinality; ++k) s.push_back(v.state_name(k));
              out.push_back(std::move(s));
            }
            return out;
          },
          "State names of every node (\"0\", \"1\", ... when unnamed).")
      .def_property_readonly(
          "cardinalities",
          [](const NetworkView& n) {
            return std::vector<int>(n.nodes.cardinalities().begin(), n.nodes.cardinalities().end());
          },
          "Cardinality of every node.")
      .def_property_readonly(
          "num_inputs", [](const NetworkView& n) { return n.network.structure().num_inputs(); },
          "Input nodes (no CPT): 0 for a static network.")
      .def_property_readonly(
          "num_outputs", [](const NetworkView& n) { return n.network.structure().num_outputs(); },
          "Nodes with a CPT.")
      .def_property_readonly(
          "structure", [](const NetworkView& n) { return n.network.structure(); },
          "A copy of the structure.")
      .def(
          "index",
          [](const NetworkView& n, const std::string& name) { return n.nodes.index_of(name); },
          py::arg("name"), "The node index of `name`.")
      .def(
          "parents",
          [](const NetworkView& n, const py::object& node) {
            const int i = node_of(n, node);
            const auto& s = n.network.structure();
            if (i < s.num_inputs()) return std::vector<int>{};
            const auto p = s.parents(i - s.num_inputs());
            return std::vector<int>(p.begin(), p.end());
          },
          py::arg("node"), "The parents (node indices, ascending) of `node`; [] for an input.")
      .def(
          "cpt",
          [](const NetworkView& n, const py::object& node) {
            const int c = output_of(n, node);
            const auto& s = n.network.structure();
            std::vector<int> cards;
            for (int p : s.parents(c)) cards.push_back(s.cardinality(p));
            const auto& t = n.network.table(c);
            return read_only(table_array(t.data(), cards, t.cardinality()));
          },
          py::arg("node"),
          "The CPT of `node` as a read-only array of shape (cardinalities of parents()..., "
          "cardinality): cpt[parent values..., value] = P(value | parents).")
      .def(
          "sample",
          [](const NetworkView& n, std::int64_t rows, std::uint64_t seed) {
            if (rows < 0) throw InvalidArgument("n must be >= 0, got " + std::to_string(rows));
            if (n.network.structure().num_inputs() != 0)
              throw InvalidArgument("sample needs a network without inputs");
            const auto w = static_cast<py::ssize_t>(n.nodes.num_variables());
            // The array's size is checked before it is allocated (numpy's index type).
            if (w > 0 && rows > std::numeric_limits<py::ssize_t>::max() /
                                    static_cast<py::ssize_t>(sizeof(int)) / w)
              throw InvalidArgument("n = " + std::to_string(rows) + " rows of " +
                                    std::to_string(w) + " values do not fit in memory");
            py::array_t<int> out({static_cast<py::ssize_t>(rows), w});
            int* data = out.mutable_data();
            {
              py::gil_scoped_release release;
              bn::Rng rng(seed);
              for (std::int64_t r = 0; r < rows; ++r)
                n.network.sample_outputs(std::span<int>(data + r * w, static_cast<std::size_t>(w)),
                                         rng);
            }
            return out;
          },
          py::arg("n"), py::arg("seed"),
          "`n` forward samples as an int array (n x variables), the same rows as `fbrl bn "
          "sample --rows n --seed seed`. Releases the GIL.")
      .def(
          "log_probability",
          [](const NetworkView& n, const py::object& given) {
            const IntArray values = int_array(given, "values");
            if (values.ndim() != 1 || values.shape(0) != n.nodes.num_variables())
              throw InvalidArgument("log_probability: expected one value per node");
            for (int i = 0; i < n.nodes.num_variables(); ++i)
              if (values.data()[i] < 0 || values.data()[i] >= n.nodes.cardinality(i))
                throw InvalidArgument("log_probability: value of '" + n.nodes.variable(i).name +
                                      "' out of range");
            return n.network.log_probability(
                std::span<const int>(values.data(), static_cast<std::size_t>(values.shape(0))));
          },
          py::arg("values"), "log P(values) of a full assignment (the outputs' CPTs).")
      .def(
          "to_bif", [](const NetworkView& n) { return bn::to_bif(n.bayes_net()); },
          "The network as BIF text.")
      .def("__repr__", [](const NetworkView& n) {
        return "<fbrl.bn.Network '" + n.name + "': " + std::to_string(n.nodes.num_variables()) +
               " nodes>";
      });
}

}  // namespace fbrl::python
