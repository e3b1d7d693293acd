// Exact joint marginals of a Network by variable elimination.
//
// Input nodes have no distribution in a 2-slice network; here they are taken as independent and
// uniform. Output tables are read through their expected CPTs. Nodes that are not ancestors of the
// query are pruned first (they sum to one), then the remaining non-query nodes are eliminated
// greedily, smallest intermediate factor first.
#pragma once

#include <span>
#include <vector>

#include "fbrl/bn/network.hpp"

namespace fbrl::bn {

/// P(nodes = x) for every joint value x of `nodes` (distinct node ids), as a flat vector in mixed
/// radix with nodes[0] most significant. Throws InvalidArgument on a bad id or when an
/// intermediate factor would exceed `max_factor_size` entries.
[[nodiscard]] std::vector<double> joint_marginal(const Network& network, std::span<const int> nodes,
                                                 std::size_t max_factor_size = 1u << 24);

}  // namespace fbrl::bn
