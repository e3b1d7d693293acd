#include "fbrl/bn/compare.hpp"

#include <algorithm>
#include <string>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/statistics.hpp"

namespace fbrl::bn {
namespace {

void check_same_nodes(const TwoSliceStructure& a, const TwoSliceStructure& b) {
  if (a.num_inputs() != b.num_inputs() || a.num_outputs() != b.num_outputs()) {
    throw InvalidArgument("cannot compare structures over different nodes (" +
                          std::to_string(a.num_inputs()) + "+" + std::to_string(a.num_outputs()) +
                          " against " + std::to_string(b.num_inputs()) + "+" +
                          std::to_string(b.num_outputs()) + ")");
  }
}

// Is u -> v an edge of s (node ids)?
bool edge(const TwoSliceStructure& s, int u, int v) {
  return !s.is_input(v) && s.has_edge(u, v - s.num_inputs());
}

// 0 no edge, 1 u -> v, 2 v -> u.
int dag_mark(const TwoSliceStructure& s, int u, int v) {
  if (edge(s, u, v)) return 1;
  if (edge(s, v, u)) return 2;
  return 0;
}

}  // namespace

StructureDifference compare_structures(const TwoSliceStructure& a, const TwoSliceStructure& b) {
  check_same_nodes(a, b);
  StructureDifference d;
  const int n = a.num_nodes();
  for (int u = 0; u < n; ++u) {
    for (int v = u + 1; v < n; ++v) {
      const int x = dag_mark(a, u, v), y = dag_mark(b, u, v);
      if (x == y) continue;
      if (x == 0) {
        ++d.extra;
      } else if (y == 0) {
        ++d.missing;
      } else {
        ++d.reversed;
      }
    }
  }
  return d;
}

int structural_hamming_distance(const TwoSliceStructure& a, const TwoSliceStructure& b) {
  return compare_structures(a, b).shd();
}

Cpdag cpdag(const TwoSliceStructure& s) {
  const int n = s.num_nodes();
  Cpdag g;
  g.num_nodes = n;
  g.mark.assign(static_cast<std::size_t>(n) * n, 0);
  auto m = [&](int u, int v) -> char& { return g.mark[static_cast<std::size_t>(u) * n + v]; };
  // Skeleton, every edge undirected.
  for (int c = 0; c < s.num_outputs(); ++c) {
    for (int p : s.parents(c)) {
      m(p, s.output_node(c)) = 1;
      m(s.output_node(c), p) = 1;
    }
  }
  // V-structures: u -> w <- v with u, v not adjacent.
  for (int c = 0; c < s.num_outputs(); ++c) {
    const auto ps = s.parents(c);
    const int w = s.output_node(c);
    for (std::size_t i = 0; i < ps.size(); ++i) {
      for (std::size_t j = i + 1; j < ps.size(); ++j) {
        if (!edge(s, ps[i], ps[j]) && !edge(s, ps[j], ps[i])) {
          m(w, ps[i]) = 0;
          m(w, ps[j]) = 0;
        }
      }
    }
  }
  // Meek's rules 1-3 until nothing changes. orient(b, c) turns b - c into b -> c.
  auto orient = [&](int b, int c) { m(c, b) = 0; };
  bool changed = true;
  while (changed) {
    changed = false;
    for (int b = 0; b < n; ++b) {
      for (int c = 0; c < n; ++c) {
        if (b == c || !g.undirected(b, c)) continue;
        bool rule = false;
        for (int a = 0; a < n && !rule; ++a) {
          if (a == b || a == c) continue;
          // R1: a -> b - c, a and c not adjacent.
          if (g.directed(a, b) && !g.adjacent(a, c)) rule = true;
          // R2: b -> a -> c with b - c.
          if (g.directed(b, a) && g.directed(a, c)) rule = true;
        }
        // R3: b - x -> c and b - y -> c with x, y not adjacent.
        for (int x = 0; x < n && !rule; ++x) {
          if (x == b || x == c || !g.undirected(b, x) || !g.directed(x, c)) continue;
          for (int y = x + 1; y < n && !rule; ++y) {
            if (y == b || y == c || !g.undirected(b, y) || !g.directed(y, c)) continue;
            if (!g.adjacent(x, y)) rule = true;
          }
        }
        if (rule) {
          orient(b, c);
          changed = true;
        }
      }
    }
  }
  return g;
}

int cpdag_hamming_distance(const TwoSliceStructure& a, const TwoSliceStructure& b) {
  check_same_nodes(a, b);
  const Cpdag x = cpdag(a), y = cpdag(b);
  const int n = a.num_nodes();
  int d = 0;
  for (int u = 0; u < n; ++u) {
    for (int v = u + 1; v < n; ++v) {
      const std::size_t uv = static_cast<std::size_t>(u) * n + v;
      const std::size_t vu = static_cast<std::size_t>(v) * n + u;
      if (x.mark[uv] != y.mark[uv] || x.mark[vu] != y.mark[vu]) ++d;
    }
  }
  return d;
}

bool markov_equivalent(const TwoSliceStructure& a, const TwoSliceStructure& b) {
  check_same_nodes(a, b);
  return cpdag(a) == cpdag(b);
}

Network fit_network(const Dataset& data, const TwoSliceStructure& s, const PriorCounts& prior) {
  const auto cards = data.space.cardinalities();
  const auto sc = s.cardinalities();
  if (!std::equal(cards.begin(), cards.end(), sc.begin(), sc.end())) {
    throw InvalidArgument("fit_network: the structure's nodes do not match the data's columns");
  }
  SufficientStatistics stats(data);
  Network net(s);
  CountTable counts, prior_counts;
  std::vector<double> row;
  for (int c = 0; c < s.num_outputs(); ++c) {
    const auto ps = s.parents(c);
    stats.count(s.output_node(c), ps, counts);
    prior.fill(s.num_inputs(), c, ps, cards, prior_counts);
    const int r = counts.cardinality();
    row.resize(static_cast<std::size_t>(r));
    for (int e = 0; e < counts.num_configs(); ++e) {
      const double total = counts.total(e) + prior_counts.total(e);
      for (int v = 0; v < r; ++v) {
        row[v] = total > 0.0 ? (counts.count(e, v) + prior_counts.count(e, v)) / total
                             : 1.0 / static_cast<double>(r);
      }
      net.table(c).set_row(e, row);
    }
  }
  return net;
}

}  // namespace fbrl::bn
