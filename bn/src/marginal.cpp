#include "fbrl/bn/marginal.hpp"

#include <algorithm>
#include <limits>
#include <string>

#include "fbrl/bn/error.hpp"

namespace fbrl::bn {
namespace {

// A dense factor over sorted node ids, mixed radix with vars[0] most significant.
struct Factor {
  std::vector<int> vars;
  std::vector<double> values;
};

std::size_t factor_size(std::span<const int> vars, std::span<const int> cards) {
  std::size_t n = 1;
  for (int v : vars) n *= static_cast<std::size_t>(cards[v]);
  return n;
}

// Strides of `sub` variables inside the layout of `vars` (0 for variables not in sub).
std::vector<std::size_t> strides_in(const std::vector<int>& vars, const std::vector<int>& sub,
                                    std::span<const int> cards) {
  std::vector<std::size_t> sub_stride(sub.size());
  std::size_t s = 1;
  for (int k = static_cast<int>(sub.size()) - 1; k >= 0; --k) {
    sub_stride[k] = s;
    s *= static_cast<std::size_t>(cards[sub[k]]);
  }
  std::vector<std::size_t> out(vars.size(), 0);
  for (std::size_t i = 0; i < vars.size(); ++i) {
    auto it = std::lower_bound(sub.begin(), sub.end(), vars[i]);
    if (it != sub.end() && *it == vars[i]) out[i] = sub_stride[it - sub.begin()];
  }
  return out;
}

// Visits every assignment of `vars` in mixed-radix order, tracking flat indices into factors whose
// strides are given. fn(position, index_a, index_b).
template <class Fn>
void for_each_assignment(const std::vector<int>& vars, std::span<const int> cards,
                         const std::vector<std::size_t>& sa, const std::vector<std::size_t>& sb,
                         Fn&& fn) {
  const std::size_t n = factor_size(vars, cards);
  std::vector<int> digit(vars.size(), 0);
  std::size_t ia = 0, ib = 0;
  for (std::size_t pos = 0; pos < n; ++pos) {
    fn(pos, ia, ib);
    for (int k = static_cast<int>(vars.size()) - 1; k >= 0; --k) {
      if (++digit[k] < cards[vars[k]]) {
        ia += sa[k];
        ib += sb[k];
        break;
      }
      ia -= sa[k] * static_cast<std::size_t>(digit[k] - 1);
      ib -= sb[k] * static_cast<std::size_t>(digit[k] - 1);
      digit[k] = 0;
    }
  }
}

Factor multiply(const Factor& a, const Factor& b, std::span<const int> cards) {
  Factor out;
  std::set_union(a.vars.begin(), a.vars.end(), b.vars.begin(), b.vars.end(),
                 std::back_inserter(out.vars));
  out.values.resize(factor_size(out.vars, cards));
  const auto sa = strides_in(out.vars, a.vars, cards);
  const auto sb = strides_in(out.vars, b.vars, cards);
  for_each_assignment(out.vars, cards, sa, sb,
                      [&](std::size_t pos, std::size_t ia, std::size_t ib) {
                        out.values[pos] = a.values[ia] * b.values[ib];
                      });
  return out;
}

Factor sum_out(const Factor& a, int var, std::span<const int> cards) {
  Factor out;
  for (int v : a.vars) {
    if (v != var) out.vars.push_back(v);
  }
  out.values.assign(factor_size(out.vars, cards), 0.0);
  const auto so = strides_in(a.vars, out.vars, cards);
  const std::vector<std::size_t> none(a.vars.size(), 0);
  for_each_assignment(a.vars, cards, so, none, [&](std::size_t pos, std::size_t io, std::size_t) {
    out.values[io] += a.values[pos];
  });
  return out;
}

}  // namespace

std::vector<double> joint_marginal(const Network& network, std::span<const int> nodes,
                                   std::size_t max_factor_size) {
  const TwoSliceStructure& s = network.structure();
  const auto cards = s.cardinalities();
  const int n = s.num_nodes();
  std::vector<char> relevant(n, 0), query(n, 0);
  std::vector<int> stack;
  for (int v : nodes) {
    if (v < 0 || v >= n) throw InvalidArgument("marginal of unknown node " + std::to_string(v));
    if (query[v]) throw InvalidArgument("node " + std::to_string(v) + " repeated in a marginal");
    query[v] = 1;
    if (!relevant[v]) {
      relevant[v] = 1;
      stack.push_back(v);
    }
  }
  while (!stack.empty()) {  // ancestors of the query
    const int v = stack.back();
    stack.pop_back();
    if (s.is_input(v)) continue;
    for (int p : s.parents(v - s.num_inputs())) {
      if (!relevant[p]) {
        relevant[p] = 1;
        stack.push_back(p);
      }
    }
  }
  std::vector<Factor> factors;
  for (int v = 0; v < n; ++v) {
    if (!relevant[v]) continue;
    Factor f;
    if (s.is_input(v)) {
      f.vars = {v};
      f.values.assign(cards[v], 1.0 / cards[v]);
    } else {
      const int j = v - s.num_inputs();
      auto ps = s.parents(j);
      f.vars.assign(ps.begin(), ps.end());
      f.vars.insert(std::lower_bound(f.vars.begin(), f.vars.end(), v), v);
      f.values.resize(factor_size(f.vars, cards));
      // Fill by walking the factor's assignments: config from parent digits, value from v.
      std::vector<int> assignment(n, 0);
      std::vector<int> digit(f.vars.size(), 0);
      for (std::size_t pos = 0; pos < f.values.size(); ++pos) {
        for (std::size_t k = 0; k < f.vars.size(); ++k) assignment[f.vars[k]] = digit[k];
        f.values[pos] = network.table(j).expected(s.parent_config(j, assignment), assignment[v]);
        for (int k = static_cast<int>(f.vars.size()) - 1; k >= 0; --k) {
          if (++digit[k] < cards[f.vars[k]]) break;
          digit[k] = 0;
        }
      }
    }
    factors.push_back(std::move(f));
  }
  // Eliminate the relevant non-query variables.
  std::vector<int> to_eliminate;
  for (int v = 0; v < n; ++v) {
    if (relevant[v] && !query[v]) to_eliminate.push_back(v);
  }
  while (!to_eliminate.empty()) {
    std::size_t best = 0, best_size = std::numeric_limits<std::size_t>::max();
    for (std::size_t i = 0; i < to_eliminate.size(); ++i) {
      std::vector<int> scope;
      for (const auto& f : factors) {
        if (std::binary_search(f.vars.begin(), f.vars.end(), to_eliminate[i])) {
          std::vector<int> u;
          std::set_union(scope.begin(), scope.end(), f.vars.begin(), f.vars.end(),
                         std::back_inserter(u));
          scope = std::move(u);
        }
      }
      const std::size_t size = factor_size(scope, cards);
      if (size < best_size) {
        best_size = size;
        best = i;
      }
    }
    if (best_size > max_factor_size) {
      throw InvalidArgument("exact marginal needs a factor of " + std::to_string(best_size) +
                            " entries (limit " + std::to_string(max_factor_size) + ")");
    }
    const int var = to_eliminate[best];
    to_eliminate.erase(to_eliminate.begin() + static_cast<std::ptrdiff_t>(best));
    Factor product{{}, {1.0}};
    std::vector<Factor> rest;
    for (auto& f : factors) {
      if (std::binary_search(f.vars.begin(), f.vars.end(), var)) {
        product = multiply(product, f, cards);
      } else {
        rest.push_back(std::move(f));
      }
    }
    rest.push_back(sum_out(product, var, cards));
    factors = std::move(rest);
  }
  Factor joint{{}, {1.0}};
  for (const auto& f : factors) {
    joint = multiply(joint, f, cards);
    if (joint.values.size() > max_factor_size) {
      throw InvalidArgument("exact marginal exceeds the factor size limit");
    }
  }
  // Reorder from sorted ids to the requested order.
  std::vector<int> order(nodes.begin(), nodes.end());
  std::vector<double> out(joint.values.size());
  const auto st = strides_in(order, joint.vars, cards);
  const std::vector<std::size_t> none(order.size(), 0);
  for_each_assignment(order, cards, st, none, [&](std::size_t pos, std::size_t ij, std::size_t) {
    out[pos] = joint.values[ij];
  });
  return out;
}

}  // namespace fbrl::bn
