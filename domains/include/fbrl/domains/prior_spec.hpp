// A Bayesian agent's prior knowledge of a factored domain as plain data: which nodes it learns,
// their structure prior and their prior mean CPTs with the total counts. Applying one to a domain
// (typically one read from a PomdpX file, whose nodes are all known) makes those nodes learned;
// the others stay known (their CPTs with the domain's large count).
//
// The JSON prior file of the command line (docs/domains.md) is parsed in the front end into a
// PriorSpec; domains itself does not read JSON (DESIGN keeps nlohmann-json out of the library
// modules), so the semantics live here and only the syntax lives there.
#pragma once

#include <vector>

#include "fbrl/domains/factored_domain.hpp"

namespace fbrl::domains {

/// One learned node (output `output` of action `action`'s network; node ids as in
/// factored_domain.hpp).
struct LearnedNodeSpec {
  /// The action whose network holds the node.
  int action = 0;
  /// The node's output index in that network.
  int output = 0;
  /// Parents every admitted graph has (node ids).
  std::vector<int> required;
  /// Parents the structure prior may add or leave out (node ids), each with its inclusion
  /// probability (1/2 for all: uniform over the admitted parent sets).
  std::vector<int> candidates;
  /// The inclusion probability of each candidate, in the order of `candidates`.
  std::vector<double> edge_probability;
  /// The maximum number of parents of this node (at least the number of required parents); -1
  /// for no bound (StructurePrior::set_max_in_degree(output, k)).
  int max_parents = -1;
  /// The prior mean CPT over `mean_parents` (sorted node ids): one row per configuration
  /// (first parent most significant), each summing to 1; and the total count C of every row.
  std::vector<int> mean_parents;
  /// The rows of the prior mean CPT, concatenated (row-major).
  std::vector<double> mean_rows;
  /// The total count C of every row of the prior counts.
  double total = 10.0;
};

/// The prior knowledge of a domain read from a prior file: the nodes that are learned (every
/// other node is known).
struct PriorSpec {
  /// The learned nodes.
  std::vector<LearnedNodeSpec> nodes;
};

/// Makes the nodes of `spec` learned in `domain`: their learned flag, prior total, structure
/// prior (every other edge into them forbidden), prior mean CPT; then recomputes the prior
/// structure, the MH proposal and the prior counts, and validates. Throws InvalidArgument naming
/// the node for bad ids, a node named twice, rows that do not fit or do not sum to 1, a cycle, a
/// bound the known nodes exceed, or a structure prior that excludes the true structure.
void apply_prior_spec(FactoredDomain& domain, const PriorSpec& spec);

/// The learned nodes of `domain` as a PriorSpec (what apply_prior_spec needs to rebuild the
/// domain's prior on a domain with the same true model whose nodes are all known).
[[nodiscard]] PriorSpec prior_spec_of(const FactoredDomain& domain);

}  // namespace fbrl::domains
