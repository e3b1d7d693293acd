// fbrl.agents: the agents of `fbrl run` (the runner's registry), driven one call at a time, and
// read access to the model belief of the factored Bayes-adaptive agents.
#include <algorithm>

#include "experiment/registry.hpp"
#include "fbrl/planning/agents.hpp"
#include "objects.hpp"

namespace fbrl::python {
namespace {

struct PyAgent {
  std::string name;
  experiment::Params params;
  std::shared_ptr<PyDomain> domain;
  std::unique_ptr<planning::Agent> agent;
  planning::FactoredBayesAgent* factored = nullptr;  ///< the same object, when it is one
  bn::Rng rng{0};
  int num_actions = 0;
};

std::shared_ptr<PyAgent> make_agent(const std::string& name, std::shared_ptr<PyDomain> domain,
                                    std::uint64_t seed, const py::dict& kwargs) {
  if (!domain) throw InvalidArgument("agents.make: no domain");
  experiment::Overrides overrides = to_overrides(kwargs);
  check_groups(overrides, {"belief", "reinvigoration", "planner"},
               "an agent (give domain parameters, horizon and discount to fbrl.domains.make)");
  for (const auto& kv : domain->overrides) overrides.insert(kv);
  auto a = std::make_shared<PyAgent>();
  a->name = name;
  a->params = experiment::resolve_params(domain->name, name, overrides);
  a->agent = experiment::make_agent(name, domain->name, a->params);
  a->factored = dynamic_cast<planning::FactoredBayesAgent*>(a->agent.get());
  a->domain = std::move(domain);
  a->rng = bn::Rng(seed);
  a->num_actions = a->domain->env->num_actions();
  return a;
}

/// The last search of the agent's planner, or nullptr for an agent without one (the agent
/// types the runner's registry makes).
const planning::SearchResult* last_search(const planning::Agent& a) {
  using Flat = domains::FlatPomdp;
  if (const auto* p = dynamic_cast<const planning::FactoredBayesAgent*>(&a))
    return &p->last_search();
  if (const auto* p = dynamic_cast<const planning::KnownModelAgent*>(&a)) return &p->last_search();
  if (const auto* p =
          dynamic_cast<const planning::TabularBayesAgent<planning::FactoredFlatRewardTerminal>*>(
              &a))
    return &p->last_search();
  if (const auto* p = dynamic_cast<const planning::FlatKnownModelAgent<Flat>*>(&a))
    return &p->last_search();
  if (const auto* p =
          dynamic_cast<const planning::TabularBayesAgent<planning::FlatModelRewardTerminal<Flat>>*>(
              &a))
    return &p->last_search();
  return nullptr;
}

planning::FactoredBayesAgent& factored(PyAgent& a) {
  if (a.factored == nullptr)
    throw InvalidArgument("agent '" + a.name +
                          "' has no factored model belief (only fba-pomcp, "
                          "no-reinvigoration and knows-structure have one)");
  // The belief is built from the prior by the first call, with the agent's engine: building it
  // here is what the first act() would do, so reading it does not change what follows.
  if (!a.factored->initialized()) a.factored->initialize(a.rng);
  return *a.factored;
}

const inference::BayesAdaptiveParticle& particle(PyAgent& a, std::int64_t i) {
  const auto& f = factored(a).belief().filter();
  if (i < 0 || i >= static_cast<std::int64_t>(f.size()))
    throw InvalidArgument("particle " + std::to_string(i) + " outside [0, " +
                          std::to_string(f.size()) + ")");
  return f.particle(static_cast<std::size_t>(i));
}

int check_action(const PyAgent& a, int action) {
  if (action < 0 || action >= a.num_actions)
    throw InvalidArgument("action " + std::to_string(action) + " outside [0, " +
                          std::to_string(a.num_actions) + ")");
  return action;
}

/// Output index of `node` (a node id of the 2-slice layout: s = 0..n-1, s' = n..2n-1, o = 2n..).
int output_of(const inference::BayesAdaptiveModel& m, int node) {
  const int n = m.num_state_features();
  if (node < n || node >= m.num_nodes())
    throw InvalidArgument("node " + std::to_string(node) + " is not an output node (" +
                          std::to_string(n) + ".." + std::to_string(m.num_nodes() - 1) + ")");
  return node - n;
}

/// A node of the agent's 2-slice networks by name ("tiger'", "hear") or node id.
int node_id(const PyAgent& a, const py::object& node) {
  if (!a.domain->factored)
    throw InvalidArgument("node: domain '" + a.domain->name + "' has no factored networks");
  return node_index(node_space(*a.domain->factored), node, "node");
}

/// Particle i's CPT of (action, node): (parents, counts array) -- the Dirichlet counts of a
/// learned node, or the known table's prior counts.
std::pair<std::vector<int>, py::array_t<double>> particle_counts(PyAgent& a, std::int64_t i,
                                                                 int action, int node) {
  const auto& p = particle(a, i);
  const auto& model = factored(a).belief().model();
  check_action(a, action);
  const int output = output_of(model, node);
  const auto& s = p.graph(action);
  std::vector<int> parents(s.parents(output).begin(), s.parents(output).end());
  std::vector<int> cards;
  for (int q : parents) cards.push_back(s.cardinality(q));
  const auto& g = p.action_graph(action);
  const int li = g.learned_index(output);
  if (li < 0) {
    const auto& t = model.known_network(action).table(output);
    return {parents, table_array(t.data(), cards, t.cardinality())};
  }
  const auto& l = g.learned()[static_cast<std::size_t>(li)];
  const auto block = p.counts(action);
  return {parents, table_array(block.subspan(static_cast<std::size_t>(l.counts),
                                             static_cast<std::size_t>(l.num_configs) *
                                                 static_cast<std::size_t>(l.cardinality)),
                               cards, l.cardinality)};
}

}  // namespace

void register_agents(py::module_& m) {
  py::class_<PyAgent, std::shared_ptr<PyAgent>>(
      m, "Agent",
      R"(An agent of `fbrl run` (belief + planner), driven one call at a time:
act() -> action; observe(action, observation, reward, terminal); end_episode(). The agent's
engine is seeded once (fbrl.agents.make(..., seed=...)) and used by every call, as the runner
does. act, observe and end_episode release the GIL.)")
      .def_readonly("name", &PyAgent::name, "The registry name.")
      .def_readonly("domain", &PyAgent::domain, "The domain it was made for.")
      .def_property_readonly(
          "params",
          [](const PyAgent& a) {
            return py::module_::import("json").attr("loads")(experiment::to_json(a.params).dump());
          },
          "Every resolved parameter, as config.json records it.")
      .def(
          "act",
          [](PyAgent& a) {
            py::gil_scoped_release release;
            const int action = a.agent->act(a.rng);
            if (action < 0 || action >= a.num_actions)
              throw Error("agent '" + a.name + "' chose action " + std::to_string(action) +
                          " outside 0.." + std::to_string(a.num_actions - 1));
            return action;
          },
          "Searches from the current belief and returns the action.")
      .def(
          "observe",
          [](PyAgent& a, int action, std::int64_t observation, double reward, bool terminal) {
            check_action(a, action);
            if (a.domain->num_observations > 0 &&
                (observation < 0 || observation >= a.domain->num_observations))
              throw InvalidArgument("observation " + std::to_string(observation) + " outside [0, " +
                                    std::to_string(a.domain->num_observations) + ")");
            py::gil_scoped_release release;
            a.agent->observe(action, observation, reward, terminal, a.rng);
          },
          py::arg("action"), py::arg("observation"), py::arg("reward"), py::arg("terminal"),
          "Takes in the real outcome of `action`: `terminal` as the environment's `terminated` "
          "(an episode cut off by the horizon passes False).")
      .def(
          "end_episode",
          [](PyAgent& a) {
            py::gil_scoped_release release;
            a.agent->end_episode(a.rng);
          },
          "Starts a new episode: the state belief resets, the model belief carries over.")
      .def_property_readonly(
          "stats",
          [](const PyAgent& a) {
            const auto s = a.agent->stats();
            py::dict d;
            d["reinvigorations"] = s.reinvigorations;
            d["belief_failures"] = s.belief_failures;
            return d;
          },
          "{'reinvigorations', 'belief_failures'} since construction.")
      .def_property_readonly(
          "node_names",
          [](const PyAgent& a) {
            if (!a.domain->factored)
              throw InvalidArgument("node_names: domain '" + a.domain->name +
                                    "' has no factored networks");
            const bn::FactoredSpace nodes = node_space(*a.domain->factored);
            std::vector<std::string> out;
            for (const auto& v : nodes.variables()) out.push_back(v.name);
            return out;
          },
          "The names of the node ids every belief method uses (s, then s' named with a trailing "
          "', then o) -- the variables of domain.true_model(action); counts and expected_cpt "
          "take a name or an id.")
      .def_property_readonly(
          "root_statistics",
          [](const PyAgent& a) {
            const planning::SearchResult* r = last_search(*a.agent);
            if (r == nullptr)
              throw InvalidArgument("agent '" + a.name + "' does not plan (no search tree)");
            if (r->visits.empty())
              throw InvalidArgument("root_statistics: no search yet (call act() first)");
            py::dict d;
            d["action"] = r->action;
            d["value"] = r->value;
            d["simulations"] = r->simulations;
            d["root_visits"] = r->root_visits;
            d["nodes"] = r->nodes;
            d["visits"] = py::array_t<std::int64_t>(static_cast<py::ssize_t>(r->visits.size()),
                                                    r->visits.data());
            d["values"] =
                py::array_t<double>(static_cast<py::ssize_t>(r->values.size()), r->values.data());
            return d;
          },
          "What the last act() searched: the chosen action, its value Q(root, action), the "
          "simulations run, N(root) (visits kept by tree reuse included), the tree's nodes, and "
          "per action the visits N(root, a) and values Q(root, a) (0 where unvisited) as numpy "
          "arrays.")
      .def_property_readonly(
          "has_model_belief", [](const PyAgent& a) { return a.factored != nullptr; },
          "True for the factored Bayes-adaptive agents (fba-pomcp, no-reinvigoration, "
          "knows-structure), whose belief the methods below read.")
      .def_property_readonly(
          "num_particles", [](PyAgent& a) { return factored(a).belief().filter().size(); },
          "Particles of the belief.")
      .def(
          "weights",
          [](PyAgent& a) {
            const auto w = factored(a).belief().filter().weights();
            return read_only(py::array_t<double>(static_cast<py::ssize_t>(w.size()), w.data()));
          },
          "The particles' normalised weights (read-only copy).")
      .def(
          "particle_graphs",
          [](PyAgent& a, std::int64_t i) {
            const auto& p = particle(a, i);
            std::vector<bn::TwoSliceStructure> out;
            for (int act = 0; act < p.num_actions(); ++act) out.push_back(p.graph(act));
            return out;
          },
          py::arg("particle"), "Particle i's graph of every action (fbrl.bn.Structure copies).")
      .def(
          "particle_state",
          [](PyAgent& a, std::int64_t i) {
            const auto s = particle(a, i).state();
            return std::vector<int>(s.begin(), s.end());
          },
          py::arg("particle"), "Particle i's state features.")
      .def(
          "counts",
          [](PyAgent& a, std::int64_t i, int action, const py::object& node) {
            return particle_counts(a, i, action, node_id(a, node));
          },
          py::arg("particle"), py::arg("action"), py::arg("node"),
          "(parents, counts) of particle i's CPT of `node` (a name, or a node id: s' = n.., o = "
          "2n..) under "
          "`action`: its Dirichlet counts, shape (parent cardinalities..., cardinality).")
      .def(
          "expected_cpt",
          [](PyAgent& a, std::int64_t i, int action, const py::object& node) {
            auto [parents, counts] = particle_counts(a, i, action, node_id(a, node));
            const py::ssize_t k = counts.shape(counts.ndim() - 1);
            double* d = counts.mutable_data();
            const py::ssize_t rows = counts.size() / k;
            for (py::ssize_t row = 0; row < rows; ++row) {
              double total = 0.0;
              for (py::ssize_t v = 0; v < k; ++v) total += d[row * k + v];
              for (py::ssize_t v = 0; v < k; ++v)
                d[row * k + v] =
                    total > 0.0 ? d[row * k + v] / total : 1.0 / static_cast<double>(k);
            }
            return std::make_pair(parents, counts);
          },
          py::arg("particle"), py::arg("action"), py::arg("node"),
          "(parents, cpt): the expected CPT (the Dirichlet mean) of particle i, as counts().")
      .def(
          "edge_probabilities",
          [](PyAgent& a, int action) {
            const auto& f = factored(a).belief().filter();
            check_action(a, action);
            const auto& model = factored(a).belief().model();
            const int nodes = model.num_nodes();
            const int outputs = model.num_outputs();
            py::array_t<double> out({nodes, nodes});
            double* d = out.mutable_data();
            std::fill(d, d + nodes * nodes, 0.0);
            for (std::size_t i = 0; i < f.size(); ++i) {
              const auto& s = f.particle(i).graph(action);
              for (int c = 0; c < outputs; ++c)
                for (int p : s.parents(c)) d[p * nodes + s.output_node(c)] += f.weight(i);
            }
            return out;
          },
          py::arg("action"),
          "The posterior edge probabilities of `action`'s graph: [parent node, child node] = "
          "weighted fraction of particles with the edge (nodes: s, s', o).");

  m.def("make", &make_agent, py::arg("name"), py::arg("domain"), py::arg("seed"), py::arg("params"),
        "Internal: use fbrl.agents.make(name, domain, seed=..., **params).");
  m.def(
      "rollout_policies",
      [] {
        const auto* spec = experiment::find_param("rollout");
        return std::vector<std::string>(spec->choices.begin(), spec->choices.end());
      },
      "The rollout policies of the planner (the choices of the `rollout` parameter).");
  m.def(
      "names",
      [] {
        std::vector<std::string> out;
        for (const auto& e : experiment::agent_entries())
          if (!e.test_only) out.emplace_back(e.name);
        return out;
      },
      "The built-in agent names.");
}

}  // namespace fbrl::python
