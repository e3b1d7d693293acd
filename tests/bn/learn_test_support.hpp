// Helpers shared by the structure-learning tests: random networks, sampled data, a fresh (cache
// free) objective, and exhaustive enumeration of every DAG on a few static nodes.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "fbrl/bn/bn.hpp"

namespace fbrl::bn::testing {

/// A random network over inputs (no parents) and outputs: output j gets each earlier node (input
/// or earlier output) as a parent with probability `density`, at most `max_parents` of them, and
/// Dirichlet(alpha) CPTs (small alpha makes strong dependences).
inline Network random_network(const std::vector<int>& input_cards,
                              const std::vector<int>& output_cards, double density, int max_parents,
                              double alpha, Rng& rng) {
  TwoSliceStructure s(input_cards, output_cards);
  const int ni = s.num_inputs();
  for (int j = 0; j < s.num_outputs(); ++j) {
    std::vector<int> ps;
    for (int p = 0; p < ni + j; ++p) {
      if (static_cast<int>(ps.size()) < max_parents && rng.uniform() < density) ps.push_back(p);
    }
    s.set_parents(j, ps);
  }
  Network prior(s, alpha);
  Network net(s);
  for (int j = 0; j < s.num_outputs(); ++j) prior.table(j).sample_dirichlet(rng, net.table(j));
  return net;
}

/// `rows` rows: inputs uniform, outputs by ancestral sampling.
inline Dataset sample_rows(const Network& net, int rows, Rng& rng) {
  const auto cards = net.structure().cardinalities();
  Dataset d(FactoredSpace::from_cardinalities(std::vector<int>(cards.begin(), cards.end())));
  std::vector<int> v(cards.size());
  const int ni = net.structure().num_inputs();
  for (int i = 0; i < rows; ++i) {
    for (int p = 0; p < ni; ++p) {
      v[p] = static_cast<int>(rng.below(static_cast<std::uint64_t>(cards[p])));
    }
    net.sample_outputs(v, rng);
    d.add_row(v);
  }
  return d;
}

/// BD score + log prior counted afresh from the data (compute_family: no cache involved).
inline double fresh_objective(BDScore& score, const StructurePrior& prior,
                              const TwoSliceStructure& s) {
  const double lp = prior.log_prior(s);
  if (lp == -HUGE_VAL) return -HUGE_VAL;
  double total = lp;
  for (int c = 0; c < s.num_outputs(); ++c) total += score.compute_family(c, s.parents(c));
  return total;
}

/// Every DAG on n static nodes (n <= 6) as per-node parent bit masks, with its objective, in a
/// callback f(masks, objective). Family terms are computed once per (node, mask). Returns the
/// number of DAGs.
template <class F>
std::int64_t for_each_dag(BDScore& score, const StructurePrior& prior, int n, F&& f) {
  std::vector<std::vector<double>> term(n, std::vector<double>(1u << n, -HUGE_VAL));
  for (int c = 0; c < n; ++c) {
    for (unsigned mask = 0; mask < (1u << n); ++mask) {
      if (mask >> c & 1U) continue;
      std::vector<int> ps;
      for (int p = 0; p < n; ++p) {
        if (mask >> p & 1U) ps.push_back(p);
      }
      if (static_cast<int>(ps.size()) > prior.max_in_degree(c)) continue;
      double lp = 0.0;
      for (int p = 0; p < n; ++p) {
        if (p == c) continue;
        const double q = prior.edge_probability(p, c);
        const bool in = mask >> p & 1U;
        if ((q <= 0.0 && in) || (q >= 1.0 && !in)) lp = -HUGE_VAL;
        if (lp != -HUGE_VAL && q > 0.0 && q < 1.0) lp += in ? std::log(q) : std::log1p(-q);
      }
      if (lp != -HUGE_VAL) term[c][mask] = score.compute_family(c, ps) + lp;
    }
  }
  std::vector<unsigned> masks(n, 0);
  std::int64_t count = 0;
  // Node c's mask has n - 1 free bits (no self-loop): code holds them, node by node.
  const std::uint64_t combos = std::uint64_t{1} << (n * (n - 1));
  for (std::uint64_t code = 0; code < combos; ++code) {
    for (int c = 0; c < n; ++c) {
      const auto bits = static_cast<unsigned>(code >> (c * (n - 1))) & ((1u << (n - 1)) - 1);
      masks[c] = (bits & ((1u << c) - 1)) | ((bits >> c) << (c + 1));
    }
    // Acyclic iff repeatedly removing nodes whose remaining parents are all removed empties it.
    unsigned removed = 0;
    for (bool progress = true; progress;) {
      progress = false;
      for (int c = 0; c < n; ++c) {
        if (!(removed >> c & 1U) && (masks[c] & ~removed) == 0) {
          removed |= 1u << c;
          progress = true;
        }
      }
    }
    if (removed != (1u << n) - 1) continue;
    double total = 0.0;
    for (int c = 0; c < n; ++c) total += term[c][masks[c]];
    if (total == -HUGE_VAL) continue;
    ++count;
    f(masks, total);
  }
  return count;
}

/// The static structure of per-node parent masks.
inline TwoSliceStructure from_masks(const std::vector<int>& cards,
                                    const std::vector<unsigned>& masks) {
  TwoSliceStructure s({}, cards);
  const int n = static_cast<int>(cards.size());
  // Insert in an order that never closes a cycle: parents first.
  unsigned placed = 0;
  while (placed != (1u << n) - 1) {
    for (int c = 0; c < n; ++c) {
      if (!(placed >> c & 1U) && (masks[c] & ~placed) == 0) {
        std::vector<int> ps;
        for (int p = 0; p < n; ++p) {
          if (masks[c] >> p & 1U) ps.push_back(p);
        }
        s.set_parents(c, ps);
        placed |= 1u << c;
      }
    }
  }
  return s;
}

}  // namespace fbrl::bn::testing
