// fbrl.bn.Network (see network_view.hpp).
#include <algorithm>
#include <cmath>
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

/// A variable from (name, cardinality) or (name, [state names]).
bn::Variable variable_of(const py::handle& item, std::size_t i) {
  const auto where = "variables[" + std::to_string(i) + "]";
  if (!py::isinstance<py::sequence>(item) || py::isinstance<py::str>(item) || py::len(item) != 2)
    throw InvalidArgument(where + ": expected (name, cardinality) or (name, [state names])");
  const auto pair = item.cast<py::sequence>();
  if (!py::isinstance<py::str>(pair[0]))
    throw InvalidArgument(where + ": the name must be a string");
  bn::Variable v;
  v.name = pair[0].cast<std::string>();
  const py::object second = pair[1];
  if (py::isinstance<py::sequence>(second) && !py::isinstance<py::str>(second)) {
    for (const auto& st : second) {
      if (!py::isinstance<py::str>(st))
        throw InvalidArgument(where + " ('" + v.name + "'): state names must be strings");
      v.states.push_back(st.cast<std::string>());
    }
    v.cardinality = static_cast<int>(v.states.size());
  } else {
    v.cardinality = checked_index(integer_arg(second, "cardinality"),
                                  std::numeric_limits<int>::max(), "cardinality");
  }
  if (v.cardinality < 1)
    throw InvalidArgument(where + " ('" + v.name + "'): needs at least one state");
  return v;
}

}  // namespace

NetworkView NetworkView::from_arrays(const py::sequence& variables, const py::object& cpts,
                                     const py::object& parents, std::int64_t num_inputs,
                                     const std::string& name) {
  std::vector<bn::Variable> vars;
  for (std::size_t i = 0; i < variables.size(); ++i) vars.push_back(variable_of(variables[i], i));
  NetworkView out;
  out.name = name;
  out.nodes = bn::FactoredSpace(std::move(vars));
  const int n = out.nodes.num_variables();
  const int inputs = checked_index(num_inputs, std::int64_t{n} + 1, "num_inputs");
  std::vector<int> in_cards, out_cards;
  for (int i = 0; i < n; ++i)
    (i < inputs ? in_cards : out_cards).push_back(out.nodes.cardinality(i));
  bn::TwoSliceStructure s(in_cards, out_cards);
  // Parents: {node: [parents]} by name or index; inputs take none.
  std::vector<std::vector<int>> lists(static_cast<std::size_t>(n - inputs));
  if (!parents.is_none()) {
    if (!py::isinstance<py::dict>(parents))
      throw InvalidArgument("parents: expected a dict {node: [parent nodes]}");
    for (const auto& [child, ps] : parents.cast<py::dict>()) {
      const int c = node_index(out.nodes, child, "parents (child)");
      if (c < inputs)
        throw InvalidArgument("parents: '" + out.nodes.variable(c).name +
                              "' is an input: it takes no parents");
      for (const auto& p : ps)
        lists[static_cast<std::size_t>(c - inputs)].push_back(
            node_index(out.nodes, p, "parents (parent)"));
    }
  }
  for (std::size_t c = 0; c < lists.size(); ++c) s.set_parents(static_cast<int>(c), lists[c]);
  out.network = bn::Network(s);
  // CPTs: {node: array of shape (parent cardinalities..., cardinality)}, every output given.
  if (!py::isinstance<py::dict>(cpts)) throw InvalidArgument("cpts: expected a dict {node: array}");
  const auto table_of = cpts.cast<py::dict>();
  std::vector<bool> given(static_cast<std::size_t>(n - inputs), false);
  for (const auto& [node, value] : table_of) {
    const int i = node_index(out.nodes, node, "cpts (node)");
    const std::string& vname = out.nodes.variable(i).name;
    if (i < inputs) throw InvalidArgument("cpts: '" + vname + "' is an input: it has no CPT");
    const int c = i - inputs;
    const py::array a = py::module_::import("numpy").attr("asarray")(value);
    const char kind = a.dtype().kind();
    if (kind != 'f' && kind != 'i' && kind != 'u')
      throw InvalidArgument("cpts['" + vname + "']: expected numbers");
    const auto t = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
    std::vector<py::ssize_t> want;
    for (int p : s.parents(c)) want.push_back(s.cardinality(p));
    want.push_back(out.nodes.cardinality(i));
    std::vector<py::ssize_t> have(t.shape(), t.shape() + t.ndim());
    if (have != want) {
      auto text = [](const std::vector<py::ssize_t>& v) {
        std::string r = "(";
        for (std::size_t j = 0; j < v.size(); ++j) r += (j > 0 ? ", " : "") + std::to_string(v[j]);
        return r + (v.size() == 1 ? ",)" : ")");
      };
      throw InvalidArgument("cpts['" + vname + "']: shape " + text(have) + " where " + text(want) +
                            " is needed (the cardinalities of its parents, ascending, then its "
                            "own)");
    }
    auto& table = out.network.table(c);
    const int k = table.cardinality();
    for (int row = 0; row < table.num_configs(); ++row) {
      std::span<const double> r(t.data() + static_cast<std::ptrdiff_t>(row) * k,
                                static_cast<std::size_t>(k));
      double total = 0.0;
      for (double x : r) {
        if (!(x >= 0.0) || !std::isfinite(x))
          throw InvalidArgument("cpts['" + vname + "']: row " + std::to_string(row) +
                                " holds a negative or non-finite entry");
        total += x;
      }
      table.set_row(row, r);
    }
    given[static_cast<std::size_t>(c)] = true;
  }
  for (std::size_t c = 0; c < given.size(); ++c)
    if (!given[c])
      throw InvalidArgument("cpts: no CPT for '" +
                            out.nodes.variable(inputs + static_cast<int>(c)).name + "'");
  return out;
}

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
      .def(py::init(&NetworkView::from_arrays), py::arg("variables"), py::arg("cpts"),
           py::arg("parents") = py::none(), py::arg("num_inputs") = 0, py::arg("name") = "network",
           R"(A network from arrays.

variables: [(name, cardinality) or (name, [state names])], the num_inputs input nodes (no CPT)
  first.
cpts: {node: array} for every other node, of shape (cardinalities of its parents in ascending
  node order..., its cardinality); cpt[parent values..., value] = P(value | parents). Rows may
  hold probabilities or counts: every row is read normalised (a row of zeros as uniform).
parents: {node: [parent nodes]} (names or indices; None: no edges); acyclic.
InvalidArgumentError naming the node on a bad name, shape, cycle or entry.)")
      .def(py::pickle(
          [](const NetworkView& n) {
            py::list vars;
            for (const auto& v : n.nodes.variables()) {
              if (v.states.empty())
                vars.append(py::make_tuple(v.name, v.cardinality));
              else
                vars.append(py::make_tuple(v.name, v.states));
            }
            const auto& s = n.network.structure();
            py::dict parents, cpts;
            for (int c = 0; c < s.num_outputs(); ++c) {
              std::vector<int> cards;
              for (int p : s.parents(c)) cards.push_back(s.cardinality(p));
              parents[py::int_(s.output_node(c))] =
                  std::vector<int>(s.parents(c).begin(), s.parents(c).end());
              const auto& t = n.network.table(c);
              cpts[py::int_(s.output_node(c))] = table_array(t.data(), cards, t.cardinality());
            }
            return py::make_tuple(vars, cpts, parents, s.num_inputs(), n.name);
          },
          [](const py::tuple& t) {
            if (t.size() != 5) throw InvalidArgument("Network: a pickle of another version");
            return NetworkView::from_arrays(t[0].cast<py::sequence>(), t[1], t[2],
                                            t[3].cast<std::int64_t>(), t[4].cast<std::string>());
          }))
      .def("__eq__",
           [](const NetworkView& a, const NetworkView& b) {
             return a.name == b.name && a.network == b.network &&
                    a.nodes.num_variables() == b.nodes.num_variables() &&
                    std::equal(a.nodes.variables().begin(), a.nodes.variables().end(),
                               b.nodes.variables().begin(), [](const auto& x, const auto& y) {
                                 return x.name == y.name && x.cardinality == y.cardinality &&
                                        x.states == y.states;
                               });
           })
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
