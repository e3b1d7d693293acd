#include "fbrl/domains/prior_spec.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "build_util.hpp"
#include "fbrl/bn/error.hpp"

namespace fbrl::domains {

using detail::require;

namespace {

// A node's name as a prior file writes it: a state feature `x`, its next value `x'`, an
// observation feature by its name.
std::string node_label(const FactoredDomain& d, int node) {
  const int n = d.num_state_features();
  if (node >= 0 && node < n) return "'" + d.state_space.variable(node).name + "'";
  if (node >= n && node < 2 * n) return "'" + d.state_space.variable(node - n).name + "''";
  if (node >= 2 * n && node < d.num_nodes())
    return "'" + d.observation_space.variable(node - 2 * n).name + "'";
  return "node " + std::to_string(node);
}

}  // namespace

void apply_prior_spec(FactoredDomain& d, const PriorSpec& spec) {
  const int n = d.num_state_features();
  const int outputs = n + d.num_observation_features();
  const int nodes = d.num_nodes();
  std::vector<std::vector<bool>> named(static_cast<std::size_t>(d.num_actions),
                                       std::vector<bool>(static_cast<std::size_t>(outputs)));
  for (const LearnedNodeSpec& s : spec.nodes) {
    require(s.action >= 0 && s.action < d.num_actions, "prior: action " + std::to_string(s.action) +
                                                           " outside 0.." +
                                                           std::to_string(d.num_actions - 1));
    require(s.output >= 0 && s.output < outputs, "prior: output " + std::to_string(s.output) +
                                                     " outside 0.." + std::to_string(outputs - 1));
    const auto a = static_cast<std::size_t>(s.action);
    const auto j = static_cast<std::size_t>(s.output);
    const int self = n + s.output;
    const std::string where =
        "prior of node " + node_label(d, self) + " under action '" + d.action_names[a] + "'";
    require(!named[a][j], where + ": the node is named twice");
    named[a][j] = true;
    require(s.candidates.size() == s.edge_probability.size(),
            where + ": one edge probability per candidate");
    require(s.total > 0.0 && std::isfinite(s.total), where + ": the total count must be > 0");
    auto check_ids = [&](const std::vector<int>& ids, const char* what) {
      for (int q : ids) {
        require(q != self, where + ": the node is listed as its own " + what + " parent");
        require(q >= 0 && q < nodes, where + ": bad " + what + " node " + std::to_string(q));
      }
    };
    check_ids(s.required, "required");
    check_ids(s.candidates, "candidate");
    check_ids(s.mean_parents, "mean parent");
    require(std::is_sorted(s.mean_parents.begin(), s.mean_parents.end()) &&
                std::adjacent_find(s.mean_parents.begin(), s.mean_parents.end()) ==
                    s.mean_parents.end(),
            where + ": the mean's parents must be sorted and distinct");
    // Every parent the domain's true graph gives this node must stay possible.
    for (int q : d.true_structure[a].parents(s.output)) {
      const bool listed =
          std::find(s.required.begin(), s.required.end(), q) != s.required.end() ||
          std::find(s.candidates.begin(), s.candidates.end(), q) != s.candidates.end();
      require(listed, where + ": the domain's own graph has the parent " + node_label(d, q) +
                          ", which is neither required nor a candidate (the true structure "
                          "would have probability 0); list it in 'required' or 'candidates'");
    }
    if (s.max_parents != -1) {
      require(s.max_parents >= static_cast<int>(s.required.size()),
              where + ": max_parents " + std::to_string(s.max_parents) + " is below the " +
                  std::to_string(s.required.size()) + " required parents");
    }

    d.learned[a][j] = true;
    d.prior_totals[a][j] = s.total;
    bn::StructurePrior& sp = d.structure_prior[a];
    for (int q = 0; q < nodes; ++q) {
      if (q != self && q < sp.num_nodes()) sp.forbid_edge(q, s.output);
    }
    for (int q : s.required) sp.require_edge(q, s.output);
    for (std::size_t k = 0; k < s.candidates.size(); ++k) {
      const double p = s.edge_probability[k];
      require(p > 0.0 && p < 1.0, where + ": edge probabilities must be in (0, 1)");
      sp.set_edge_probability(s.candidates[k], s.output, p);
    }
    sp.set_max_in_degree(s.output,
                         s.max_parents == -1 ? std::numeric_limits<int>::max() : s.max_parents);
    bn::Network& mean = d.prior_model[a];
    try {
      mean.set_parents(s.output, s.mean_parents);
    } catch (const InvalidArgument& e) {
      throw InvalidArgument(where + ": the mean's parents: " + e.what());
    }
    bn::CountTable& table = mean.table(s.output);
    const auto card = static_cast<std::size_t>(table.cardinality());
    require(s.mean_rows.size() == static_cast<std::size_t>(table.num_configs()) * card,
            where + ": the mean has " + std::to_string(s.mean_rows.size()) + " numbers, expected " +
                std::to_string(table.num_configs()) + " rows of " + std::to_string(card));
    for (int c = 0; c < table.num_configs(); ++c) {
      const std::span<const double> row =
          std::span<const double>(s.mean_rows).subspan(static_cast<std::size_t>(c) * card, card);
      double sum = 0.0;
      for (double x : row) {
        require(x >= 0.0 && std::isfinite(x), where + ": a negative or non-finite probability");
        sum += x;
      }
      require(std::abs(sum - 1.0) <= 1e-6,
              where + ": row " + std::to_string(c) + " of the mean does not sum to 1");
      table.set_row(c, row);
    }
  }
  for (std::size_t a = 0; a < static_cast<std::size_t>(d.num_actions); ++a) {
    d.prior_structure[a] = required_structure(d.structure_prior[a], d.true_structure[a]);
    const auto cands = d.structure_prior[a].candidates();
    d.proposal.edges[a].assign(cands.begin(), cands.end());
  }
  d.prior_counts = prior_counts_from_model(d.prior_model, d.prior_totals);
  validate(d);
}

PriorSpec prior_spec_of(const FactoredDomain& d) {
  PriorSpec spec;
  const int n = d.num_state_features();
  const int outputs = n + d.num_observation_features();
  for (int a = 0; a < d.num_actions; ++a) {
    const auto ua = static_cast<std::size_t>(a);
    const bn::StructurePrior& sp = d.structure_prior[ua];
    for (int j = 0; j < outputs; ++j) {
      if (!d.learned[ua][static_cast<std::size_t>(j)]) continue;
      LearnedNodeSpec s;
      s.action = a;
      s.output = j;
      for (const bn::Edge& e : sp.required()) {
        if (e.child == j) s.required.push_back(e.parent);
      }
      for (const bn::Edge& e : sp.candidates()) {
        if (e.child != j) continue;
        s.candidates.push_back(e.parent);
        s.edge_probability.push_back(sp.edge_probability(e.parent, j));
      }
      s.max_parents =
          sp.max_in_degree(j) == std::numeric_limits<int>::max() ? -1 : sp.max_in_degree(j);
      const bn::Network& mean = d.prior_model[ua];
      const auto ps = mean.structure().parents(j);
      s.mean_parents.assign(ps.begin(), ps.end());
      const bn::CountTable& table = mean.table(j);
      for (int c = 0; c < table.num_configs(); ++c) {
        for (int v = 0; v < table.cardinality(); ++v) s.mean_rows.push_back(table.count(c, v));
      }
      s.total = d.prior_totals[ua][static_cast<std::size_t>(j)];
      spec.nodes.push_back(std::move(s));
    }
  }
  return spec;
}

}  // namespace fbrl::domains
