// fbrl.bn: networks with named variables and states, BIF files, sampling, BD scores of a
// structure on data, structure MCMC, the 2-slice structure with its edits and proposals.
#include <algorithm>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <variant>

#include "common.hpp"
#include "fbrl/bn/bn.hpp"
#include "network_view.hpp"

namespace fbrl::python {
namespace {

using bn::TwoSliceStructure;

// ---- data and parent sets -------------------------------------------------------------------

/// `data` as a Dataset: a CSV path (read by bn::read_csv, header = variable names) or a 2-D int
/// array whose columns are `schema`'s variables (or X0, X1, ... with cardinality max + 1).
bn::Dataset to_dataset(const py::object& data, const NetworkView* schema) {
  const bn::FactoredSpace* space = schema != nullptr ? &schema->nodes : nullptr;
  if (py::isinstance<py::str>(data) || py::hasattr(data, "__fspath__")) {
    const auto path = py::module_::import("os").attr("fspath")(data).cast<std::string>();
    require_file(path);
    return bn::read_csv(path, space);
  }
  return dataset_from_array(int_array(data, "data"), space);
}

/// Throws InvalidArgument unless `s` is a static structure on the variables of `space` (their
/// count and cardinalities).
void check_on_space(const TwoSliceStructure& s, const bn::FactoredSpace& space) {
  const auto cards = space.cardinalities();
  const auto have = s.cardinalities();
  if (s.num_inputs() != 0 || !std::equal(have.begin(), have.end(), cards.begin(), cards.end()))
    throw InvalidArgument("parents: a structure of " + std::to_string(s.num_inputs()) +
                          " inputs and " + std::to_string(s.num_outputs()) +
                          " outputs (or other cardinalities) for " +
                          std::to_string(space.num_variables()) + " variables of the data");
}

/// Throws InvalidArgument unless `s` has the node counts `prior` is over.
void check_shapes(const TwoSliceStructure& s, const bn::StructurePrior& prior) {
  if (s.num_inputs() != prior.num_inputs() || s.num_outputs() != prior.num_outputs())
    throw InvalidArgument("structure of " + std::to_string(s.num_inputs()) + " inputs and " +
                          std::to_string(s.num_outputs()) + " outputs with a prior over " +
                          std::to_string(prior.num_inputs()) + " inputs and " +
                          std::to_string(prior.num_outputs()) + " outputs");
}

/// The largest StructurePrior accepted: (inputs + outputs) x outputs edge probabilities (8 bytes
/// each) are stored, so the size is checked before they are allocated.
constexpr std::int64_t kMaxPriorEntries = std::int64_t{1} << 26;

bn::StructurePrior make_structure_prior(std::int64_t num_inputs, std::int64_t num_outputs,
                                        double edge_probability, bool allow_intra_slice) {
  if (num_inputs < 0 || num_outputs < 0)
    throw InvalidArgument("num_inputs and num_outputs must be >= 0, got " +
                          std::to_string(num_inputs) + " and " + std::to_string(num_outputs));
  if (num_outputs > 0 && num_inputs > kMaxPriorEntries / num_outputs - num_outputs)
    throw InvalidArgument("a structure prior over " + std::to_string(num_inputs) + " inputs and " +
                          std::to_string(num_outputs) +
                          " outputs would hold (inputs + outputs) x outputs edge probabilities; "
                          "at most " +
                          std::to_string(kMaxPriorEntries) + " are supported");
  return {static_cast<int>(num_inputs), static_cast<int>(num_outputs), edge_probability,
          allow_intra_slice};
}

/// The structure `parents` describes on the variables of `space` (a static network: no inputs):
/// a Structure, a Network (its structure), a dict {child: [parents]} or a list of parent lists,
/// with variables as names or indices.
TwoSliceStructure to_structure(const py::object& parents, const bn::FactoredSpace& space) {
  const std::vector<int> cards(space.cardinalities().begin(), space.cardinalities().end());
  if (py::isinstance<TwoSliceStructure>(parents)) {
    auto s = parents.cast<TwoSliceStructure>();
    check_on_space(s, space);
    return s;
  }
  if (py::isinstance<NetworkView>(parents)) {
    auto s = parents.cast<const NetworkView&>().network.structure();
    check_on_space(s, space);
    return s;
  }
  std::vector<std::vector<int>> lists(cards.size());
  if (py::isinstance<py::dict>(parents)) {
    for (const auto& [child, ps] : parents.cast<py::dict>()) {
      auto& list = lists[static_cast<std::size_t>(node_index(space, child, "parents (child)"))];
      for (const auto& p : ps) list.push_back(node_index(space, p, "parents (parent)"));
    }
  } else {
    const auto seq = parents.cast<py::sequence>();
    if (seq.size() != cards.size())
      throw InvalidArgument("parents: " + std::to_string(seq.size()) + " parent lists for " +
                            std::to_string(cards.size()) + " variables");
    for (std::size_t c = 0; c < cards.size(); ++c)
      for (const auto& p : seq[c].cast<py::sequence>())
        lists[c].push_back(node_index(space, p, "parents (parent)"));
  }
  TwoSliceStructure s({}, cards);
  // Each intermediate structure holds a subset of the final edges, so it is acyclic when the
  // final one is; a cycle is reported by the set_parents that closes it.
  for (std::size_t c = 0; c < lists.size(); ++c) s.set_parents(static_cast<int>(c), lists[c]);
  return s;
}

bn::PriorCounts make_prior(const std::string& kind, double ess, const NetworkView* prior) {
  if (kind == "bdeu") return bn::PriorCounts::bdeu(ess);
  if (kind == "k2") return bn::PriorCounts::k2();
  if (kind == "bde") {
    if (prior == nullptr) throw InvalidArgument("score 'bde' needs a prior network (prior=...)");
    return bn::PriorCounts::bde(prior->network, ess);
  }
  throw InvalidArgument("unknown score '" + kind + "' (known: bdeu, k2, bde)");
}

struct ScoreResult {
  double total = 0.0;
  py::array_t<double> families;
  std::vector<std::string> variables;
};

ScoreResult bd_score(const py::object& data, const py::object& parents, const std::string& score,
                     double ess, const NetworkView* prior) {
  const bn::Dataset d = to_dataset(data, prior);
  const TwoSliceStructure s = to_structure(parents, d.space);
  std::vector<double> families;
  {
    py::gil_scoped_release release;
    bn::BDScore scorer(d, make_prior(score, ess, prior));
    families = scorer.families(s);
  }
  ScoreResult r;
  for (double f : families) r.total += f;
  r.families = py::array_t<double>(static_cast<py::ssize_t>(families.size()), families.data());
  for (const auto& v : d.space.variables()) r.variables.push_back(v.name);
  return r;
}

struct McmcResult {
  py::array_t<double> edge_probability;
  TwoSliceStructure best;
  double best_log_posterior = 0.0;
  double best_score = 0.0;
  double acceptance_rate = 0.0;
  std::int64_t samples = 0;
  std::vector<std::string> variables;
};

/// The Python view of an MCMC run (order MCMC's through bn::as_structure_mcmc_result), with
/// `best_score` the score of result.best.
McmcResult to_mcmc_result(const bn::StructureMcmcResult& result, double best_score,
                          const bn::Dataset& d) {
  const int n = d.num_columns();
  McmcResult r;
  r.edge_probability = py::array_t<double>({n, n});
  std::copy(result.edge_probability.begin(), result.edge_probability.end(),
            r.edge_probability.mutable_data());
  r.best = result.best;
  r.best_score = best_score;
  r.best_log_posterior = result.best_log_posterior;
  r.acceptance_rate = result.acceptance_rate();
  r.samples = result.samples;
  for (const auto& v : d.space.variables()) r.variables.push_back(v.name);
  return r;
}

/// The structure prior of the learners: uniform over edges of n nodes, at most `max_parents`
/// parents per node (-1: no bound here).
bn::StructurePrior bounded_structure_prior(int n, int max_parents) {
  bn::StructurePrior prior = make_structure_prior(0, n, 0.5, true);
  if (max_parents >= 0) prior.set_max_in_degree(max_parents);
  return prior;
}

McmcResult structure_mcmc(const py::object& data, std::int64_t iterations, std::int64_t burn_in,
                          std::uint64_t seed, const std::string& score, double ess,
                          const NetworkView* prior, int max_parents, double reverse_probability,
                          std::int64_t thin) {
  if (iterations < 0 || burn_in < 0) throw InvalidArgument("iterations and burn_in must be >= 0");
  if (max_parents < -1)
    throw InvalidArgument("max_parents must be >= 0 (or -1: unbounded), got " +
                          std::to_string(max_parents));
  const bn::Dataset d = to_dataset(data, prior);
  const int n = d.num_columns();
  bn::StructureMcmcResult result;
  double best_score = 0.0;
  {
    py::gil_scoped_release release;
    bn::BDScore scorer(d, make_prior(score, ess, prior));
    const bn::StructurePrior structure_prior = bounded_structure_prior(n, max_parents);
    TwoSliceStructure start(
        {}, std::vector<int>(d.space.cardinalities().begin(), d.space.cardinalities().end()));
    bn::StructureMcmcOptions options;
    options.iterations = iterations;
    options.burn_in = burn_in;
    options.thin = thin;
    options.reverse_probability = reverse_probability;
    bn::Rng rng(seed);
    result = bn::run_structure_mcmc(scorer, structure_prior, start, options, rng);
    best_score = scorer.total(result.best);
  }
  return to_mcmc_result(result, best_score, d);
}

McmcResult order_mcmc(const py::object& data, std::int64_t iterations, std::int64_t burn_in,
                      std::uint64_t seed, const std::string& score, double ess,
                      const NetworkView* prior, int max_parents, std::int64_t thin) {
  // As `fbrl bn mcmc --sampler order`: max_parents -1 means the sampler's bound 3.
  if (iterations < 1) throw InvalidArgument("iterations must be >= 1 (order MCMC records samples)");
  if (burn_in < 0) throw InvalidArgument("burn_in must be >= 0");
  if (thin < 1) throw InvalidArgument("thin must be >= 1");
  if (max_parents < -1)
    throw InvalidArgument("max_parents must be >= 0 (or -1: 3), got " +
                          std::to_string(max_parents));
  const bn::Dataset d = to_dataset(data, prior);
  const bn::StructurePrior structure_prior = bounded_structure_prior(d.num_columns(), max_parents);
  bn::StructureMcmcResult result;
  double best_score = 0.0;
  {
    py::gil_scoped_release release;
    bn::BDScore scorer(d, make_prior(score, ess, prior));
    bn::OrderMcmcOptions options;
    options.max_parents = max_parents < 0 ? 3 : max_parents;
    options.iterations = iterations;
    options.burn_in = burn_in;
    options.thin = thin;
    bn::Rng rng(seed);
    result =
        bn::as_structure_mcmc_result(bn::run_order_mcmc(scorer, structure_prior, options, rng));
    best_score = scorer.total(result.best);
  }
  return to_mcmc_result(result, best_score, d);
}

struct LearnResult {
  TwoSliceStructure structure;
  double score = 0.0;
  double objective = 0.0;
  std::int64_t moves = 0;
  int climbs = 0;
  std::vector<std::string> variables;
  py::dict parents;  ///< {variable: [parent names]}
};

/// Edges (from, to) given by name or index, as node ids of `space`.
std::vector<std::pair<int, int>> edge_list(const py::object& edges, const bn::FactoredSpace& space,
                                           const char* what) {
  std::vector<std::pair<int, int>> out;
  if (edges.is_none()) return out;
  for (const auto& e : edges) {
    if (!py::isinstance<py::sequence>(e) || py::isinstance<py::str>(e) || py::len(e) != 2)
      throw InvalidArgument(std::string(what) + ": expected (from, to) pairs");
    const auto pair = e.cast<py::sequence>();
    const int f = node_index(space, pair[0], what);
    const int t = node_index(space, pair[1], what);
    if (f == t)
      throw InvalidArgument(std::string(what) + ": edge from '" + space.variable(f).name +
                            "' to itself");
    out.emplace_back(f, t);
  }
  return out;
}

/// `fbrl bn learn`: hill climbing (method "hc") or tabu search on data, with the same prior
/// (max_parents, whitelist, blacklist) and options.
LearnResult learn(const std::string& method, const py::object& data, const std::string& score,
                  double ess, const NetworkView* prior, int max_parents, int restarts,
                  int perturbation, int tabu_length, int patience, const py::object& whitelist,
                  const py::object& blacklist, const py::object& start, std::uint64_t seed) {
  if (max_parents < -1)
    throw InvalidArgument("max_parents must be >= 0 (or -1: unbounded), got " +
                          std::to_string(max_parents));
  if (perturbation < 0)
    throw InvalidArgument("perturbation must be >= 0, got " + std::to_string(perturbation));
  const bn::Dataset d = to_dataset(data, prior);
  bn::StructurePrior structure_prior = bounded_structure_prior(d.num_columns(), max_parents);
  for (const auto& [f, t] : edge_list(blacklist, d.space, "blacklist"))
    structure_prior.forbid_edge(f, t);
  for (const auto& [f, t] : edge_list(whitelist, d.space, "whitelist")) {
    if (structure_prior.edge_probability(f, t) == 0.0)
      throw InvalidArgument("edge " + d.space.variable(f).name + " -> " + d.space.variable(t).name +
                            " is both whitelisted and blacklisted");
    structure_prior.require_edge(f, t);
  }
  std::optional<TwoSliceStructure> first;
  if (!start.is_none()) first = to_structure(start, d.space);
  bn::SearchResult r;
  {
    py::gil_scoped_release release;
    bn::BDScore scorer(d, make_prior(score, ess, prior));
    if (method == "hc") {
      bn::HillClimbOptions options;
      options.start = first;
      options.restarts = restarts;
      options.perturbation = perturbation;
      bn::Rng rng(seed);
      r = bn::hill_climb(scorer, structure_prior, options, rng);
    } else {
      bn::TabuOptions options;
      options.start = first;
      options.tabu_length = tabu_length;
      options.patience = patience;
      r = bn::tabu_search(scorer, structure_prior, options);
    }
  }
  LearnResult out;
  out.structure = r.structure;
  out.score = r.score;
  out.objective = r.objective;
  out.moves = r.moves;
  out.climbs = r.climbs;
  for (const auto& v : d.space.variables()) out.variables.push_back(v.name);
  for (int c = 0; c < r.structure.num_outputs(); ++c) {
    py::list ps;
    for (int p : r.structure.parents(c)) ps.append(d.space.variable(p).name);
    out.parents[py::str(d.space.variable(c).name)] = ps;
  }
  return out;
}

std::vector<std::vector<int>> parent_lists(const TwoSliceStructure& s) {
  std::vector<std::vector<int>> out;
  for (int c = 0; c < s.num_outputs(); ++c)
    out.emplace_back(s.parents(c).begin(), s.parents(c).end());
  return out;
}

bn::EditKind parse_kind(const std::string& kind) {
  if (kind == "add") return bn::EditKind::kAdd;
  if (kind == "remove") return bn::EditKind::kRemove;
  if (kind == "reverse") return bn::EditKind::kReverse;
  throw InvalidArgument("unknown edit kind '" + kind + "' (known: add, remove, reverse)");
}
const char* kind_name(bn::EditKind k) {
  return k == bn::EditKind::kAdd ? "add" : k == bn::EditKind::kRemove ? "remove" : "reverse";
}

// Python addresses every node of a structure by its node id (inputs 0..I-1, outputs
// I..I+O-1), as the networks, the belief arrays and the MCMC posteriors do; the C++ methods
// take a child as an output index. A child must be an output node.
int output_of(int num_inputs, int num_outputs, std::int64_t node, const char* what) {
  if (node < num_inputs || node >= static_cast<std::int64_t>(num_inputs) + num_outputs)
    throw InvalidArgument(std::string(what) + " " + std::to_string(node) +
                          " is not an output node (the outputs are nodes " +
                          std::to_string(num_inputs) + ".." +
                          std::to_string(num_inputs + num_outputs - 1) + ")");
  return static_cast<int>(node - num_inputs);
}
int output_of(const TwoSliceStructure& s, std::int64_t node, const char* what) {
  return output_of(s.num_inputs(), s.num_outputs(), node, what);
}
// An Edit holds node ids in Python; the C++ edit's child is an output index.
bn::EdgeEdit to_output_child(const TwoSliceStructure& s, bn::EdgeEdit e) {
  e.child = output_of(s, e.child, "edit child");
  return e;
}
bn::Proposal to_node_child(const TwoSliceStructure& s, bn::Proposal p) {
  p.edit.child += s.num_inputs();
  return p;
}

}  // namespace

void register_bn(py::module_& m) {
  py::class_<bn::Rng>(m, "Rng",
                      "The engine of fbrl's random draws (xoshiro256++), seeded "
                      "explicitly. Passed to the proposals below.")
      .def(py::init<std::uint64_t>(), py::arg("seed"), "An engine seeded with `seed`.")
      .def("uniform", &bn::Rng::uniform, "A uniform double in [0, 1).")
      .def(
          "below",
          [](bn::Rng& r, std::uint64_t n) {
            if (n == 0) throw InvalidArgument("n must be >= 1");
            return r.below(n);
          },
          py::arg("n"), "A uniform integer in [0, n), n >= 1.");

  py::class_<bn::EdgeEdit>(m, "Edit",
                           "One edge edit: kind 'add', 'remove' or 'reverse' of the edge "
                           "parent -> child, both node ids (the child an output node).")
      .def(py::init([](const std::string& kind, int parent, int child) {
             if (parent < 0 || child < 0)
               throw InvalidArgument("Edit: parent and child must be >= 0, got " +
                                     std::to_string(parent) + " and " + std::to_string(child));
             return bn::EdgeEdit{parse_kind(kind), parent, child};
           }),
           py::arg("kind"), py::arg("parent"), py::arg("child"),
           "Edit('add'|'remove'|'reverse', parent node, child output).")
      .def_property_readonly(
          "kind", [](const bn::EdgeEdit& e) { return kind_name(e.kind); },
          "'add', 'remove' or 'reverse'.")
      .def_readonly("parent", &bn::EdgeEdit::parent, "The parent, a node id.")
      .def_readonly("child", &bn::EdgeEdit::child, "The child, a node id (an output node).")
      .def("__eq__", [](const bn::EdgeEdit& a, const bn::EdgeEdit& b) { return a == b; })
      .def("__repr__", [](const bn::EdgeEdit& e) {
        return "Edit('" + std::string(kind_name(e.kind)) + "', " + std::to_string(e.parent) + ", " +
               std::to_string(e.child) + ")";
      });

  py::class_<TwoSliceStructure>(
      m, "Structure",
      "A 2-slice structure: input nodes 0..I-1 (no parents) and output nodes I..I+O-1 whose "
      "parents are inputs or other outputs (acyclic). A static Bayes net has I = 0. Every node, "
      "parent or child, is addressed by its node id.")
      .def(py::init<std::vector<int>, std::vector<int>>(), py::arg("input_cardinalities"),
           py::arg("output_cardinalities"),
           "An edgeless structure on nodes of these cardinalities.")
      .def_property_readonly("num_inputs", &TwoSliceStructure::num_inputs, "Input nodes (I).")
      .def_property_readonly("num_outputs", &TwoSliceStructure::num_outputs, "Output nodes (O).")
      .def_property_readonly("num_nodes", &TwoSliceStructure::num_nodes, "I + O.")
      .def_property_readonly("num_edges", &TwoSliceStructure::num_edges, "Edges in all.")
      .def_property_readonly(
          "cardinalities",
          [](const TwoSliceStructure& s) {
            return std::vector<int>(s.cardinalities().begin(), s.cardinalities().end());
          },
          "Cardinality of every node (inputs first).")
      .def(
          "parents",
          [](const TwoSliceStructure& s, std::int64_t node) {
            const auto p = s.parents(output_of(s, node, "node"));
            return std::vector<int>(p.begin(), p.end());
          },
          py::arg("node"), "The parents (node ids, ascending) of output node `node`.")
      .def("parent_lists", &parent_lists,
           "The parents of every output node in node order (entry k: node I + k).")
      .def(
          "edges",
          [](const TwoSliceStructure& s) {
            std::vector<std::pair<int, int>> out;
            for (int c = 0; c < s.num_outputs(); ++c)
              for (int p : s.parents(c)) out.emplace_back(p, s.output_node(c));
            return out;
          },
          "Every edge as (parent node, child node), by child then parent.")
      .def(
          "set_parents",
          [](TwoSliceStructure& s, std::int64_t node, const std::vector<int>& parents) {
            s.set_parents(output_of(s, node, "node"), parents);
          },
          py::arg("node"), py::arg("parents"),
          "Replaces the parents of output node `node` (InvalidArgumentError on a bad id or a "
          "cycle).")
      .def(
          "has_edge",
          [](const TwoSliceStructure& s, std::int64_t parent, std::int64_t child) {
            return s.has_edge(checked_index(parent, s.num_nodes(), "parent"),
                              output_of(s, child, "child"));
          },
          py::arg("parent"), py::arg("child"), "Is node `parent` a parent of node `child`?")
      .def(
          "creates_cycle",
          [](const TwoSliceStructure& s, std::int64_t parent, std::int64_t child) {
            return s.creates_cycle(checked_index(parent, s.num_nodes(), "parent"),
                                   output_of(s, child, "child"));
          },
          py::arg("parent"), py::arg("child"), "Would adding parent -> child close a cycle?")
      .def(
          "can_apply",
          [](const TwoSliceStructure& s, const bn::EdgeEdit& e) {
            return bn::is_applicable(s, to_output_child(s, e));
          },
          py::arg("edit"), "Is `edit` legal here (edge present/absent as needed, no cycle)?")
      .def(
          "apply",
          [](TwoSliceStructure& s, const bn::EdgeEdit& e) {
            bn::apply_edit(s, to_output_child(s, e));
          },
          py::arg("edit"),
          "Applies `edit` in place (InvalidArgumentError, unchanged, when it is not legal).")
      .def(
          "copy", [](const TwoSliceStructure& s) { return s; }, "An independent copy.")
      .def(py::pickle(
          [](const TwoSliceStructure& s) {
            const auto cards = s.cardinalities();
            const auto inputs = static_cast<std::ptrdiff_t>(s.num_inputs());
            return py::make_tuple(std::vector<int>(cards.begin(), cards.begin() + inputs),
                                  std::vector<int>(cards.begin() + inputs, cards.end()),
                                  parent_lists(s));
          },
          [](const py::tuple& t) {
            if (t.size() != 3) throw InvalidArgument("Structure: a pickle of another version");
            TwoSliceStructure s(t[0].cast<std::vector<int>>(), t[1].cast<std::vector<int>>());
            const auto lists = t[2].cast<std::vector<std::vector<int>>>();
            if (static_cast<int>(lists.size()) != s.num_outputs())
              throw InvalidArgument("Structure: a pickle of another version");
            // Parents in topological order would be needed only for intermediate cycles, which
            // a subset of an acyclic graph's edges cannot have.
            for (int c = 0; c < s.num_outputs(); ++c)
              s.set_parents(c, lists[static_cast<std::size_t>(c)]);
            return s;
          }))
      .def("__eq__",
           [](const TwoSliceStructure& a, const TwoSliceStructure& b) {
             return a.cardinalities().size() == b.cardinalities().size() &&
                    std::equal(a.cardinalities().begin(), a.cardinalities().end(),
                               b.cardinalities().begin()) &&
                    a.num_inputs() == b.num_inputs() && parent_lists(a) == parent_lists(b);
           })
      .def("__repr__", [](const TwoSliceStructure& s) {
        return "<fbrl.bn.Structure " + std::to_string(s.num_inputs()) + " inputs, " +
               std::to_string(s.num_outputs()) + " outputs, " + std::to_string(s.num_edges()) +
               " edges>";
      });

  py::class_<bn::StructurePrior>(
      m, "StructurePrior",
      "A prior over structures: an independent probability per edge (0 forbidden, 1 required, "
      "else a candidate) and an optional in-degree bound.")
      .def(py::init(&make_structure_prior), py::arg("num_inputs"), py::arg("num_outputs"),
           py::arg("edge_probability") = 0.5, py::arg("allow_intra_slice") = true,
           "Every input -> output edge (and output -> output when allow_intra_slice) gets "
           "`edge_probability`; self-loops are impossible.")
      .def(
          "edge_probability",
          [](const bn::StructurePrior& p, std::int64_t parent, std::int64_t child) {
            return p.edge_probability(checked_index(parent, p.num_nodes(), "parent"),
                                      output_of(p.num_inputs(), p.num_outputs(), child, "child"));
          },
          py::arg("parent"), py::arg("child"), "Prior probability of parent node -> child node.")
      .def(
          "set_edge_probability",
          [](bn::StructurePrior& p, std::int64_t parent, std::int64_t child, double prob) {
            p.set_edge_probability(checked_index(parent, p.num_nodes(), "parent"),
                                   output_of(p.num_inputs(), p.num_outputs(), child, "child"),
                                   prob);
          },
          py::arg("parent"), py::arg("child"), py::arg("p"), "Sets it (0: forbidden, 1: required).")
      .def("set_max_in_degree", py::overload_cast<int>(&bn::StructurePrior::set_max_in_degree),
           py::arg("k"), "At most k parents per output.")
      .def(
          "set_max_in_degree",
          [](bn::StructurePrior& p, std::int64_t child, int k) {
            p.set_max_in_degree(output_of(p.num_inputs(), p.num_outputs(), child, "child"), k);
          },
          py::arg("child"), py::arg("k"), "At most k parents of output node `child` only.")
      .def(
          "max_in_degree",
          [](const bn::StructurePrior& p, std::int64_t child) {
            return p.max_in_degree(output_of(p.num_inputs(), p.num_outputs(), child, "child"));
          },
          py::arg("child"),
          "The bound of output node `child` (a very large number when unbounded).")
      .def("admits", &bn::StructurePrior::admits, py::arg("structure"),
           "Required edges present, no forbidden edge, in-degree bound respected?")
      .def("log_prior", &bn::StructurePrior::log_prior, py::arg("structure"),
           "log P(structure) up to a constant (-inf when not admitted).")
      .def(
          "candidates",
          [](const bn::StructurePrior& p) {
            std::vector<std::pair<int, int>> out;
            for (const auto& e : p.candidates())
              out.emplace_back(e.parent, p.num_inputs() + e.child);
            return out;
          },
          "The candidate edges (parent node, child node), by (child, parent).");

  py::class_<bn::Proposal>(m, "Proposal",
                           "A proposed edit, whether it is legal, and its log proposal ratio "
                           "log q(G | G') - log q(G' | G).")
      .def_readonly("edit", &bn::Proposal::edit, "The proposed Edit.")
      .def_readonly("legal", &bn::Proposal::legal, "False when nothing could be proposed.")
      .def_readonly("log_proposal_ratio", &bn::Proposal::log_proposal_ratio,
                    "log q(G | G') - log q(G' | G).");
  m.def(
      "propose_toggle",
      [](const TwoSliceStructure& s, const bn::StructurePrior& prior, bn::Rng& rng) {
        check_shapes(s, prior);
        return to_node_child(s, bn::propose_toggle(s, prior, rng));
      },
      py::arg("structure"), py::arg("prior"), py::arg("rng"),
      "Toggles a uniformly drawn candidate edge of `prior` (InvalidArgumentError when the "
      "structure's node counts differ from the prior's).");
  m.def(
      "propose_reverse",
      [](const TwoSliceStructure& s, const bn::StructurePrior& prior, bn::Rng& rng) {
        check_shapes(s, prior);
        return to_node_child(s, bn::propose_reverse(s, prior, rng));
      },
      py::arg("structure"), py::arg("prior"), py::arg("rng"),
      "Reverses a uniformly drawn reversible edge (shapes checked as propose_toggle).");
  m.def(
      "toggle_proposal",
      [](const TwoSliceStructure& s, const bn::StructurePrior& prior, std::int64_t index) {
        check_shapes(s, prior);
        return to_node_child(
            s, bn::toggle_proposal(
                   s, prior,
                   checked_index(index, static_cast<std::int64_t>(prior.candidates().size()),
                                 "index")));
      },
      py::arg("structure"), py::arg("prior"), py::arg("index"),
      "The toggle of candidate number `index` (0 <= index < len(prior.candidates())).");

  register_network(m);

  m.def(
      "read_bif",
      [](const py::object& given) {
        const std::string path = path_arg(given, "path");
        require_file(path);
        return NetworkView::from(bn::read_bif(path));
      },
      py::arg("path"), "Reads a BIF file into a Network (ParseError naming the line).");
  m.def(
      "parse_bif", [](const std::string& text) { return NetworkView::from(bn::parse_bif(text)); },
      py::arg("text"), "Parses BIF text into a Network.");
  m.def(
      "write_bif",
      [](const NetworkView& net, const py::object& given) {
        const std::string path = path_arg(given, "path");
        const std::string text = bn::to_bif(net.bayes_net());
        bn::BayesNet check = bn::parse_bif(text);  // fails loudly rather than write a bad file
        (void)check;
        std::ofstream out(path);
        if (!out) throw InvalidArgument("cannot write file '" + path + "'");
        out << text;
        if (!out) throw InvalidArgument("error writing file '" + path + "'");
      },
      py::arg("network"), py::arg("path"), "Writes a static Network as a BIF file.");

  py::class_<ScoreResult>(m, "ScoreResult", "A BD score: the total and one score per family.")
      .def_readonly("total", &ScoreResult::total, "log P(data | structure), the sum of families.")
      .def_readonly("families", &ScoreResult::families,
                    "Per variable: the log marginal likelihood of its family.")
      .def_readonly("variables", &ScoreResult::variables, "The variables of `families`.")
      .def("__iter__",
           [](const ScoreResult& r) { return py::iter(py::make_tuple(r.total, r.families)); })
      .def("__repr__", [](const ScoreResult& r) {
        return "<fbrl.bn.ScoreResult total=" + std::to_string(r.total) + ">";
      });
  m.def("bd_score", &bd_score, py::arg("data"), py::arg("parents"), py::arg("score") = "bdeu",
        py::arg("ess") = 1.0, py::arg("prior") = nullptr,
        R"(The Bayesian-Dirichlet score of a structure on complete discrete data.

data: a 2-D int array (rows x variables) or a CSV path (header = variable names). With an array
  the variables are `prior`'s when given, else X0, X1, ... with cardinality max + 1 per column.
parents: a Structure, a Network, a dict {child: [parents]} or a list of parent lists (variables
  as names or indices).
score: 'bdeu' (equivalent sample size `ess`), 'k2', or 'bde' (prior counts ess x P_prior,
  needs `prior`).
Returns a ScoreResult (total, families); it unpacks as `total, families = bd_score(...)`.
The same computation as `fbrl bn score`. Releases the GIL.)");

  py::class_<McmcResult>(m, "McmcResult", "What structure MCMC found.")
      .def_readonly("edge_probability", &McmcResult::edge_probability,
                    "n x n: [parent, child] = posterior probability of the edge.")
      .def_readonly("best", &McmcResult::best, "The structure of highest log posterior seen.")
      .def_readonly("best_log_posterior", &McmcResult::best_log_posterior)
      .def_readonly("best_score", &McmcResult::best_score, "BD score of `best`.")
      .def_readonly("acceptance_rate", &McmcResult::acceptance_rate, "Accepted / proposed.")
      .def_readonly("samples", &McmcResult::samples, "States recorded.")
      .def_readonly("variables", &McmcResult::variables, "The variables, in matrix order.");
  m.def("order_mcmc", &order_mcmc, py::arg("data"), py::arg("iterations") = 10000,
        py::arg("burn_in") = 1000, py::arg("seed") = 1, py::arg("score") = "bdeu",
        py::arg("ess") = 1.0, py::arg("prior") = nullptr, py::arg("max_parents") = -1,
        py::arg("thin") = 1,
        R"(Order MCMC (Friedman and Koller's sampler over node orders) on data: edge posteriors.

The same chain as `fbrl bn mcmc --sampler order` with the same arguments and seed (max_parents
-1: the sampler's bound of 3 parents). data as for bd_score. Returns an McmcResult.
Releases the GIL.)");

  py::class_<LearnResult>(m, "LearnResult", "What a structure search found.")
      .def_readonly("structure", &LearnResult::structure, "The best Structure found.")
      .def_readonly("score", &LearnResult::score, "Its BD score.")
      .def_readonly("objective", &LearnResult::objective, "Its BD score + log structure prior.")
      .def_readonly("moves", &LearnResult::moves, "Moves applied (perturbations included).")
      .def_readonly("climbs", &LearnResult::climbs, "Hill climbs run (1 for tabu search).")
      .def_readonly("variables", &LearnResult::variables, "The variables, in column order.")
      .def_readonly("parents", &LearnResult::parents, "{variable: [parent names]}.")
      .def("__repr__", [](const LearnResult& r) {
        return "<fbrl.bn.LearnResult score=" + std::to_string(r.score) + ", " +
               std::to_string(r.structure.num_edges()) + " edges>";
      });
  m.def(
      "hill_climb",
      [](const py::object& data, const std::string& score, double ess, const NetworkView* prior,
         int max_parents, int restarts, int perturbation, const py::object& whitelist,
         const py::object& blacklist, const py::object& start, std::uint64_t seed) {
        return learn("hc", data, score, ess, prior, max_parents, restarts, perturbation, 10, 10,
                     whitelist, blacklist, start, seed);
      },
      py::arg("data"), py::arg("score") = "bdeu", py::arg("ess") = 1.0, py::arg("prior") = nullptr,
      py::arg("max_parents") = -1, py::arg("restarts") = 0, py::arg("perturbation") = 1,
      py::arg("whitelist") = py::none(), py::arg("blacklist") = py::none(),
      py::arg("start") = py::none(), py::arg("seed") = 1,
      R"(Greedy hill climbing with random restarts: `fbrl bn learn --method hc`.

data as for bd_score; whitelist / blacklist: (from, to) edges (names or indices) every result
must have / may not have; start: a first structure (as bd_score's parents); seed: the restarts'
perturbations. Returns a LearnResult (structure, score, objective, moves, climbs, parents).)");
  m.def(
      "tabu_search",
      [](const py::object& data, const std::string& score, double ess, const NetworkView* prior,
         int max_parents, int tabu_length, int patience, const py::object& whitelist,
         const py::object& blacklist, const py::object& start) {
        return learn("tabu", data, score, ess, prior, max_parents, 0, 1, tabu_length, patience,
                     whitelist, blacklist, start, 1);
      },
      py::arg("data"), py::arg("score") = "bdeu", py::arg("ess") = 1.0, py::arg("prior") = nullptr,
      py::arg("max_parents") = -1, py::arg("tabu_length") = 10, py::arg("patience") = 10,
      py::arg("whitelist") = py::none(), py::arg("blacklist") = py::none(),
      py::arg("start") = py::none(),
      R"(Tabu search: `fbrl bn learn --method tabu` (deterministic). Arguments as hill_climb.)");
  m.def(
      "compare",
      [](const py::object& a, const py::object& b) {
        const auto& sa = a.cast<const TwoSliceStructure&>();
        const auto& sb = b.cast<const TwoSliceStructure&>();
        if (sa.num_inputs() != sb.num_inputs() || sa.num_outputs() != sb.num_outputs())
          throw InvalidArgument("compare: structures of " + std::to_string(sa.num_nodes()) +
                                " and " + std::to_string(sb.num_nodes()) + " nodes");
        const bn::StructureDifference d = bn::compare_structures(sa, sb);
        const int cpdag = bn::cpdag_hamming_distance(sa, sb);
        py::dict out;
        out["shd"] = d.shd();
        out["extra"] = d.extra;
        out["missing"] = d.missing;
        out["reversed"] = d.reversed;
        out["cpdag_shd"] = cpdag;
        out["markov_equivalent"] = cpdag == 0;
        out["edges_a"] = sa.num_edges();
        out["edges_b"] = sb.num_edges();
        return out;
      },
      py::arg("a"), py::arg("b"),
      "`fbrl bn compare A B` on two Structures (a Network's .structure): shd, extra, missing, "
      "reversed (of b against a), cpdag_shd, markov_equivalent, edges_a, edges_b.");
  m.def(
      "fit_cpts",
      [](const py::object& data, const py::object& parents, const std::string& score, double ess,
         const NetworkView* prior, const std::string& name) {
        const bn::Dataset d = to_dataset(data, prior);
        const TwoSliceStructure s = to_structure(parents, d.space);
        bn::BayesNet fitted;
        fitted.name = name;
        fitted.space = d.space;
        fitted.network = bn::fit_network(d, s, make_prior(score, ess, prior));
        return NetworkView::from(std::move(fitted));
      },
      py::arg("data"), py::arg("parents"), py::arg("score") = "bdeu", py::arg("ess") = 1.0,
      py::arg("prior") = nullptr, py::arg("name") = "learned",
      "A Network with the structure `parents` and the CPTs fitted to data: the posterior mean "
      "under the score's prior counts (the BIF `fbrl bn learn --format bif` writes).");

  m.def("structure_mcmc", &structure_mcmc, py::arg("data"), py::arg("iterations") = 10000,
        py::arg("burn_in") = 1000, py::arg("seed") = 1, py::arg("score") = "bdeu",
        py::arg("ess") = 1.0, py::arg("prior") = nullptr, py::arg("max_parents") = -1,
        py::arg("reverse_probability") = 0.2, py::arg("thin") = 1,
        R"(Structure MCMC (add/remove/reverse proposals, uniform structure prior) on data.

The same chain as `fbrl bn mcmc` with the same arguments and seed. data as for bd_score.
Returns an McmcResult whose edge_probability[parent, child] is the posterior edge probability.
Releases the GIL.)");
}

}  // namespace fbrl::python
