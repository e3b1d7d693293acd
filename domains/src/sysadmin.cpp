#include "fbrl/domains/sysadmin.hpp"

#include <cmath>
#include <string>
#include <vector>

#include "build_util.hpp"

namespace fbrl::domains {

using detail::require;

FactoredDomain make_sysadmin(const SysAdminParams& p) {
  const int n = p.machines;
  require(n >= 2 && n <= kSysAdminMaxMachines,
          "sysadmin: " + std::to_string(n) + " machines is outside [2, " +
              std::to_string(kSysAdminMaxMachines) +
              "] (the joint observation's 2^n values need an int64 index)");
  require(p.topology == "ring" || p.topology == "star",
          "sysadmin: unknown topology '" + p.topology + "' (ring or star)");
  auto probability = [](double x) { return x >= 0.0 && x <= 1.0; };
  require(probability(p.up_stay) && probability(p.up_stay - p.up_drop) && probability(p.recover) &&
              probability(p.signal_accuracy) && probability(p.prior_stay),
          "sysadmin: a probability outside [0, 1]");
  require(p.max_parents >= 2, "sysadmin: max_parents must be >= 2");
  require(p.prior_total > 0.0 && std::isfinite(p.prior_total), "sysadmin: prior_total must be > 0");
  require(p.known_count > 0.0 && std::isfinite(p.known_count), "sysadmin: known_count must be > 0");
  require(p.horizon >= 1, "sysadmin: horizon must be >= 1");

  FactoredDomain d;
  d.name = "sysadmin-" + p.topology + "-" + std::to_string(n);
  std::vector<bn::Variable> machines;
  std::vector<bn::Variable> signals;
  for (int i = 0; i < n; ++i) {
    machines.push_back({"m" + std::to_string(i), 2, {"down", "up"}});
    signals.push_back({"s" + std::to_string(i), 2, {"seen-down", "seen-up"}});
  }
  d.state_space = bn::FactoredSpace(std::move(machines));
  d.observation_space = bn::FactoredSpace(std::move(signals));
  d.num_actions = n + 1;
  for (int i = 0; i < n; ++i) d.action_names.push_back("reboot-" + std::to_string(i));
  d.action_names.emplace_back("nothing");
  d.discount = p.discount;
  d.reward_range = n;
  d.horizon = p.horizon;

  // The machines each machine depends on (besides itself).
  std::vector<std::vector<int>> neighbours(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    if (p.topology == "ring") neighbours[static_cast<std::size_t>(i)] = {(i + n - 1) % n};
    if (p.topology == "star" && i > 0) neighbours[static_cast<std::size_t>(i)] = {0};
  }

  const std::vector<int> in(static_cast<std::size_t>(n), 2);
  std::vector<int> out = in;
  out.insert(out.end(), in.begin(), in.end());
  for (int a = 0; a <= n; ++a) {
    bn::TwoSliceStructure st(in, out);
    for (int i = 0; i < n; ++i) {
      if (i != a) {
        std::vector<int> ps = neighbours[static_cast<std::size_t>(i)];
        ps.push_back(i);
        st.set_parents(i, std::move(ps));
      }
      st.set_parents(n + i, {n + i});
    }
    bn::Network net(st);
    bn::Network prior(st);
    for (int i = 0; i < n; ++i) {
      if (i == a) {
        auto up = [](std::span<const int>, std::span<double> row) { detail::point_mass(row, 1); };
        detail::fill_table(net, i, up);
        detail::fill_table(prior, i, up);
      } else {
        const auto parents = st.parents(i);
        detail::fill_table(net, i, [&](std::span<const int> pv, std::span<double> row) {
          int self = 0;
          int down = 0;
          for (std::size_t k = 0; k < parents.size(); ++k) {
            if (parents[k] == i) {
              self = pv[k];
            } else {
              down += pv[k] == 0;
            }
          }
          const double others = static_cast<double>(parents.size() - 1);
          const double up =
              self == 1 ? p.up_stay - p.up_drop * (others > 0 ? down / others : 0.0) : p.recover;
          row[1] = up;
          row[0] = 1.0 - up;
        });
        detail::fill_table(prior, i, [&](std::span<const int> pv, std::span<double> row) {
          int self = 0;
          for (std::size_t k = 0; k < parents.size(); ++k) {
            if (parents[k] == i) self = pv[k];
          }
          row[self] = p.prior_stay;
          row[1 - self] = 1.0 - p.prior_stay;
        });
      }
      auto signal = [&](std::span<const int> pv, std::span<double> row) {
        row[pv[0]] = p.signal_accuracy;
        row[1 - pv[0]] = 1.0 - p.signal_accuracy;
      };
      detail::fill_table(net, n + i, signal);
      detail::fill_table(prior, n + i, signal);
    }
    bn::StructurePrior sp(n, 2 * n, 0.0);
    std::vector<bool> learned(static_cast<std::size_t>(2 * n), false);
    std::vector<double> totals(static_cast<std::size_t>(2 * n), p.known_count);
    for (int j = 0; j < 2 * n; ++j) {
      if (j < n && j != a) {
        sp.require_edge(j, j);  // its own previous status
        for (int q = 0; q < n; ++q) {
          if (q != j) sp.set_edge_probability(q, j, 0.5);
        }
        learned[static_cast<std::size_t>(j)] = true;
        totals[static_cast<std::size_t>(j)] = p.prior_total;
      } else {
        for (int q : st.parents(j)) sp.require_edge(q, j);
      }
    }
    sp.set_max_in_degree(p.max_parents);
    detail::add_action(d, std::move(net), std::move(sp), std::move(prior), std::move(learned),
                       std::move(totals));
  }
  d.start = bn::Network(bn::TwoSliceStructure({}, in));
  for (int i = 0; i < n; ++i) {
    detail::fill_table(d.start, i, [](std::span<const int>, std::span<double> row) {
      detail::point_mass(row, 1);
    });
  }
  d.reward = [](std::span<const int>, int, std::span<const int> s_next) {
    double up = 0.0;
    for (int v : s_next) up += v;
    return up;
  };
  d.terminal = [](std::span<const int>, int, std::span<const int>) { return false; };
  d.prior_counts = prior_counts_from_model(d.prior_model, d.prior_totals);
  validate(d);
  return d;
}

}  // namespace fbrl::domains
