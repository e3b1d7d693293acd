// Helpers the domain factories share (not installed).
#pragma once

#include <algorithm>
#include <span>
#include <string>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/network.hpp"
#include "fbrl/bn/structure_prior.hpp"
#include "fbrl/domains/factored_domain.hpp"

namespace fbrl::domains::detail {

/// Fills the table of output `output` row by row: row_fn(parent_values, row) receives the values
/// of the output's parents (in the structure's sorted parent order) and writes the probabilities.
template <class RowFn>
void fill_table(bn::Network& net, int output, RowFn&& row_fn) {
  const bn::TwoSliceStructure& st = net.structure();
  const std::span<const int> parents = st.parents(output);
  std::vector<int> pv(parents.size(), 0);
  std::vector<double> row(static_cast<std::size_t>(st.cardinality(st.output_node(output))), 0.0);
  const int configs = st.num_parent_configs(output);
  for (int c = 0; c < configs; ++c) {
    int rest = c;
    for (int k = static_cast<int>(parents.size()) - 1; k >= 0; --k) {
      const int card = st.cardinality(parents[k]);
      pv[k] = rest % card;
      rest /= card;
    }
    std::fill(row.begin(), row.end(), 0.0);
    row_fn(std::span<const int>(pv), std::span<double>(row));
    net.table(output).set_row(c, row);
  }
}

/// A row putting all mass on `value`.
inline void point_mass(std::span<double> row, int value) {
  std::fill(row.begin(), row.end(), 0.0);
  row[value] = 1.0;
}

/// A uniform row.
inline void uniform(std::span<double> row) {
  std::fill(row.begin(), row.end(), 1.0 / static_cast<double>(row.size()));
}

inline void require(bool ok, const std::string& what) {
  if (!ok) throw InvalidArgument(what);
}

/// Appends one action's pieces to a domain under construction: its true network and structure,
/// its structure prior (whose candidates are also the MH proposal's edges, and whose required
/// edges are the agents' starting graph), the believed model, the learned flags and the per-node
/// prior totals.
inline void add_action(FactoredDomain& d, bn::Network truth, bn::StructurePrior prior,
                       bn::Network believed, std::vector<bool> learned,
                       std::vector<double> totals) {
  const bn::TwoSliceStructure& structure = truth.structure();
  d.prior_structure.push_back(required_structure(prior, structure));
  d.proposal.edges.emplace_back(prior.candidates().begin(), prior.candidates().end());
  d.structure_prior.push_back(std::move(prior));
  d.learned.push_back(std::move(learned));
  d.prior_totals.push_back(std::move(totals));
  d.true_structure.push_back(structure);
  d.true_model.push_back(std::move(truth));
  d.prior_model.push_back(std::move(believed));
}

}  // namespace fbrl::domains::detail
