#include "fbrl/domains/factored_domain.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "build_util.hpp"
#include "fbrl/bn/error.hpp"

namespace fbrl::domains {

namespace {

/// Configurations of `parents` (validated: sorted, distinct, in range, not the node itself).
int num_configs_of(const bn::TwoSliceStructure& st, int output, std::span<const int> parents) {
  const int self = st.output_node(output);
  std::int64_t configs = 1;
  for (std::size_t k = 0; k < parents.size(); ++k) {
    const int p = parents[k];
    if (p < 0 || p >= st.num_nodes() || p == self || (k > 0 && parents[k - 1] >= p)) {
      throw InvalidArgument("prior counts of output " + std::to_string(output) +
                            ": parent ids must be sorted, distinct nodes other than the node "
                            "itself (bad id " +
                            std::to_string(p) + ")");
    }
    configs *= st.cardinality(p);
    if (configs > std::numeric_limits<int>::max()) {
      throw InvalidArgument("prior counts of output " + std::to_string(output) +
                            ": too many parent configurations");
    }
  }
  return static_cast<int>(configs);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Structure priors

bn::TwoSliceStructure required_structure(const bn::StructurePrior& prior,
                                         const bn::TwoSliceStructure& shape) {
  bn::TwoSliceStructure g(std::vector<int>(shape.cardinalities().begin(),
                                           shape.cardinalities().begin() + shape.num_inputs()),
                          std::vector<int>(shape.cardinalities().begin() + shape.num_inputs(),
                                           shape.cardinalities().end()));
  prior.add_required_edges(g);
  return g;
}

bn::TwoSliceStructure sample_structure(const bn::StructurePrior& prior,
                                       const bn::TwoSliceStructure& shape, bn::Rng& rng) {
  if (prior.num_inputs() != shape.num_inputs() || prior.num_outputs() != shape.num_outputs()) {
    throw InvalidArgument("sample_structure: the prior and the shape have different nodes");
  }
  std::vector<std::vector<int>> parents(static_cast<std::size_t>(shape.num_outputs()));
  for (const bn::Edge& e : prior.required()) parents[e.child].push_back(e.parent);
  for (const bn::Edge& e : prior.candidates()) {
    if (rng.uniform() < prior.edge_probability(e.parent, e.child)) {
      parents[e.child].push_back(e.parent);
    }
  }
  // Rewrite only the outputs whose parents differ from the shape's: clear them all first, then
  // set them; every intermediate graph is a subgraph of the result, so a cycle is reported only
  // when the draw itself is cyclic.
  bn::TwoSliceStructure g = shape;
  std::vector<int> changed;
  for (int j = 0; j < g.num_outputs(); ++j) {
    auto& ps = parents[j];
    std::sort(ps.begin(), ps.end());
    if (static_cast<int>(ps.size()) > prior.max_in_degree(j)) {
      throw InvalidArgument("structure prior draw gives output " + std::to_string(j) + " " +
                            std::to_string(ps.size()) + " parents, above the maximum " +
                            std::to_string(prior.max_in_degree(j)));
    }
    const auto current = g.parents(j);
    if (!std::equal(ps.begin(), ps.end(), current.begin(), current.end())) changed.push_back(j);
  }
  for (int j : changed) {
    if (!g.parents(j).empty()) g.set_parents(j, {});
  }
  for (int j : changed) {
    if (!parents[j].empty()) g.set_parents(j, std::move(parents[j]));
  }
  return g;
}

std::vector<int> StructureProposal::actions_with_candidates() const {
  std::vector<int> actions;
  for (std::size_t a = 0; a < edges.size(); ++a) {
    if (!edges[a].empty()) actions.push_back(static_cast<int>(a));
  }
  return actions;
}

// ---------------------------------------------------------------------------------------------
// Prior counts

void fill_counts_from_model(const bn::Network& model, int output, std::span<const int> parents,
                            double total, bn::CountTable& out) {
  const bn::TwoSliceStructure& st = model.structure();
  if (output < 0 || output >= st.num_outputs()) {
    throw InvalidArgument("prior counts: output index " + std::to_string(output) +
                          " out of range (" + std::to_string(st.num_outputs()) + " outputs)");
  }
  if (!(total > 0.0) || !std::isfinite(total)) {
    throw InvalidArgument("prior counts: total " + std::to_string(total) + " of output " +
                          std::to_string(output) + " must be positive and finite");
  }
  const int self = st.output_node(output);
  const int configs = num_configs_of(st, output, parents);
  // The model's parents that the requested set lacks are averaged out uniformly.
  const std::span<const int> model_parents = st.parents(output);
  std::vector<int> missing;
  for (int q : model_parents) {
    if (!std::binary_search(parents.begin(), parents.end(), q)) missing.push_back(q);
  }
  std::int64_t missing_configs = 1;
  for (int q : missing) missing_configs *= st.cardinality(q);

  const int card = st.cardinality(self);
  if (out.num_configs() != configs || out.cardinality() != card) {
    throw InvalidArgument("prior counts of output " + std::to_string(output) + ": table is " +
                          std::to_string(out.num_configs()) + " x " +
                          std::to_string(out.cardinality()) + ", the parent set needs " +
                          std::to_string(configs) + " x " + std::to_string(card));
  }
  const bn::CountTable& cpt = model.table(output);
  std::vector<int> values(static_cast<std::size_t>(st.num_nodes()), 0);
  std::vector<double> row(static_cast<std::size_t>(card), 0.0);
  const double weight = total / static_cast<double>(missing_configs);
  for (int c = 0; c < configs; ++c) {
    int rest = c;
    for (int k = static_cast<int>(parents.size()) - 1; k >= 0; --k) {
      const int cp = st.cardinality(parents[k]);
      values[parents[k]] = rest % cp;
      rest /= cp;
    }
    std::fill(row.begin(), row.end(), 0.0);
    for (std::int64_t mc = 0; mc < missing_configs; ++mc) {
      std::int64_t r = mc;
      for (int k = static_cast<int>(missing.size()) - 1; k >= 0; --k) {
        const int cq = st.cardinality(missing[k]);
        values[missing[k]] = static_cast<int>(r % cq);
        r /= cq;
      }
      const int mconfig = st.parent_config(output, values);
      for (int v = 0; v < card; ++v) row[v] += weight * cpt.expected(mconfig, v);
    }
    out.set_row(c, row);
  }
}

bn::CountTable counts_from_model(const bn::Network& model, int output, std::span<const int> parents,
                                 double total) {
  const bn::TwoSliceStructure& st = model.structure();
  if (output < 0 || output >= st.num_outputs()) {
    throw InvalidArgument("prior counts: output index " + std::to_string(output) +
                          " out of range (" + std::to_string(st.num_outputs()) + " outputs)");
  }
  bn::CountTable out(num_configs_of(st, output, parents), st.cardinality(st.output_node(output)));
  fill_counts_from_model(model, output, parents, total, out);
  return out;
}

bn::CountTable prior_table(const FactoredDomain& domain, int action, int output,
                           std::span<const int> parents) {
  if (action < 0 || action >= domain.num_actions) {
    throw InvalidArgument("prior counts: action " + std::to_string(action) + " out of range");
  }
  const bn::TwoSliceStructure& st = domain.true_structure[action];
  if (output < 0 || output >= st.num_outputs()) {
    throw InvalidArgument("prior counts: output " + std::to_string(output) + " out of range");
  }
  bn::CountTable out(num_configs_of(st, output, parents), st.cardinality(st.output_node(output)));
  domain.prior_counts(action, output, parents, out);
  return out;
}

PriorCountsFunction prior_counts_from_model(std::vector<bn::Network> model,
                                            std::vector<std::vector<double>> totals) {
  if (model.size() != totals.size()) {
    throw InvalidArgument("prior counts: " + std::to_string(model.size()) + " models but " +
                          std::to_string(totals.size()) + " total lists");
  }
  for (std::size_t a = 0; a < model.size(); ++a) {
    if (static_cast<int>(totals[a].size()) != model[a].num_outputs()) {
      throw InvalidArgument("prior counts: action " + std::to_string(a) + " has " +
                            std::to_string(totals[a].size()) + " totals for " +
                            std::to_string(model[a].num_outputs()) + " outputs");
    }
  }
  return [model = std::move(model), totals = std::move(totals)](
             int action, int output, std::span<const int> parents, bn::CountTable& out) {
    if (action < 0 || action >= static_cast<int>(model.size())) {
      throw InvalidArgument("prior counts: action " + std::to_string(action) + " out of range");
    }
    if (output < 0 || output >= model[action].num_outputs()) {
      throw InvalidArgument("prior counts: output " + std::to_string(output) + " out of range");
    }
    fill_counts_from_model(model[action], output, parents, totals[action][output], out);
  };
}

bn::Network prior_network(const FactoredDomain& domain, int action,
                          const bn::TwoSliceStructure& graph) {
  bn::Network net(graph);
  for (int j = 0; j < graph.num_outputs(); ++j) {
    domain.prior_counts(action, j, graph.parents(j), net.table(j));
  }
  return net;
}

// ---------------------------------------------------------------------------------------------
// validate

void validate(const FactoredDomain& d) {
  const std::string where = "domain '" + d.name + "': ";
  auto fail = [&](const std::string& what) { throw InvalidArgument(where + what); };
  const int n = d.num_state_features();
  const int m = d.num_observation_features();
  const auto A = static_cast<std::size_t>(d.num_actions);
  if (n < 1) fail("no state features");
  if (d.num_actions < 1) fail("no actions");
  if (d.action_names.size() != A) fail("action_names has the wrong size");
  if (!(d.discount > 0.0 && d.discount <= 1.0)) fail("discount outside (0, 1]");
  if (!(d.reward_range >= 0.0) || !std::isfinite(d.reward_range)) fail("bad reward_range");
  if (d.horizon < 1) fail("horizon must be >= 1");
  if (!d.reward || !d.terminal) fail("missing reward or terminal function");
  if (!d.prior_counts) fail("missing prior_counts");
  if (d.true_model.size() != A || d.true_structure.size() != A || d.structure_prior.size() != A ||
      d.prior_structure.size() != A || d.learned.size() != A || d.proposal.edges.size() != A ||
      d.prior_model.size() != A || d.prior_totals.size() != A) {
    fail("a per-action vector does not have num_actions entries");
  }
  std::vector<int> cards;
  for (int i = 0; i < n; ++i) cards.push_back(d.state_space.cardinality(i));
  std::vector<int> all = cards;
  all.insert(all.end(), cards.begin(), cards.end());
  for (int k = 0; k < m; ++k) all.push_back(d.observation_space.cardinality(k));

  auto check_shape = [&](const bn::TwoSliceStructure& st, const std::string& what) {
    if (st.num_inputs() != n || st.num_outputs() != n + m) {
      fail(what + " has " + std::to_string(st.num_inputs()) + " inputs and " +
           std::to_string(st.num_outputs()) + " outputs, expected " + std::to_string(n) + " and " +
           std::to_string(n + m));
    }
    if (!std::equal(all.begin(), all.end(), st.cardinalities().begin(), st.cardinalities().end())) {
      fail(what + " has node cardinalities different from the state/observation spaces");
    }
    for (int j = 0; j < n + m; ++j) {
      for (int p : st.parents(j)) {
        if (j < n && p >= 2 * n) {
          fail(what + ": next-state output " + std::to_string(j) + " has observation parent " +
               std::to_string(p));
        }
        if (j >= n && (p < n || p >= 2 * n)) {
          fail(what + ": observation output " + std::to_string(j) +
               " has a parent outside the next-state slice (node " + std::to_string(p) + ")");
        }
      }
    }
  };

  for (std::size_t a = 0; a < A; ++a) {
    const std::string act = "action " + std::to_string(a) + " (" + d.action_names[a] + ")";
    check_shape(d.true_model[a].structure(), "true model of " + act);
    check_shape(d.prior_structure[a], "prior structure of " + act);
    check_shape(d.prior_model[a].structure(), "prior model of " + act);
    if (!(d.true_structure[a] == d.true_model[a].structure())) {
      fail("true_structure of " + act + " differs from its true model");
    }
    try {
      d.true_model[a].validate_probabilities(1e-9);
      d.prior_model[a].validate_probabilities(1e-9);
    } catch (const InvalidArgument& e) {
      fail("model of " + act + ": " + e.what());
    }
    const bn::StructurePrior& sp = d.structure_prior[a];
    if (sp.num_inputs() != n || sp.num_outputs() != n + m) {
      fail("structure prior of " + act + " has the wrong number of nodes");
    }
    if (!sp.admits(d.true_structure[a])) {
      fail("the structure prior of " + act + " gives the true structure probability 0");
    }
    if (!sp.admits(d.prior_structure[a])) {
      fail("the structure prior of " + act + " gives the prior structure probability 0");
    }
    const auto cands = sp.candidates();
    if (!std::equal(cands.begin(), cands.end(), d.proposal.edges[a].begin(),
                    d.proposal.edges[a].end())) {
      fail("the proposal edges of " + act + " are not the structure prior's candidates");
    }
    if (static_cast<int>(d.learned[a].size()) != n + m) fail("learned flags of " + act);
    if (static_cast<int>(d.prior_totals[a].size()) != n + m) fail("prior totals of " + act);
  }
  const bn::TwoSliceStructure& s0 = d.start.structure();
  if (s0.num_inputs() != 0 || s0.num_outputs() != n ||
      !std::equal(cards.begin(), cards.end(), s0.cardinalities().begin(),
                  s0.cardinalities().end())) {
    fail("the start network must be static with the state features as outputs");
  }
  try {
    d.start.validate_probabilities(1e-9);
  } catch (const InvalidArgument& e) {
    fail(std::string("start distribution: ") + e.what());
  }
}

}  // namespace fbrl::domains
