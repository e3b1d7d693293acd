#include "fbrl/domains/tiger.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "build_util.hpp"

namespace fbrl::domains {

using detail::require;

double tiger_reward(const TigerParams& params, int tiger_position, int action) {
  if (action == tiger::kListen) return params.listen_reward;
  return action == tiger_position ? params.tiger_reward : params.treasure_reward;
}

FactoredDomain make_tiger(const TigerParams& p) {
  require(p.k >= 0 && p.k <= 24, "tiger: k = " + std::to_string(p.k) + " outside [0, 24]");
  require(p.listen_accuracy >= 0.0 && p.listen_accuracy <= 1.0,
          "tiger: listen_accuracy outside [0, 1]");
  require(p.prior_correct >= 0.0 && p.prior_correct <= 1.0, "tiger: prior_correct outside [0, 1]");
  require(p.edge_probability > 0.0 && p.edge_probability < 1.0,
          "tiger: edge_probability outside (0, 1)");
  require(p.prior_total > 0.0 && std::isfinite(p.prior_total), "tiger: prior_total must be > 0");
  require(p.known_count > 0.0 && std::isfinite(p.known_count), "tiger: known_count must be > 0");
  require(p.horizon >= 1, "tiger: horizon must be >= 1");

  const int n = p.k + 1;  // state features
  const int m = 1;        // observation features
  FactoredDomain d;
  d.name = p.k == 0 ? "tiger" : "factored-tiger";
  if (!p.episodic) d.name += "-continuing";

  std::vector<bn::Variable> vars;
  vars.push_back({"tiger", 2, {"left", "right"}});
  for (int i = 1; i <= p.k; ++i) vars.push_back({"f" + std::to_string(i), 2, {}});
  d.state_space = bn::FactoredSpace(std::move(vars));
  d.observation_space = bn::FactoredSpace({{"hear", 2, {"hear-left", "hear-right"}}});
  d.num_actions = 3;
  d.action_names = {"open-left", "open-right", "listen"};
  d.discount = p.discount;
  d.reward_range = std::max({p.listen_reward, p.treasure_reward, p.tiger_reward}) -
                   std::min({p.listen_reward, p.treasure_reward, p.tiger_reward});
  d.horizon = p.horizon;

  const std::vector<int> in(static_cast<std::size_t>(n), 2);
  std::vector<int> out = in;
  out.push_back(2);
  const bn::TwoSliceStructure empty(in, out);
  const int hear = n;  // output index of the observation

  for (int a = 0; a < 3; ++a) {
    bn::TwoSliceStructure st = empty;
    if (a == tiger::kListen) {
      for (int i = 0; i < n; ++i) st.set_parents(i, {i});
      st.set_parents(hear, {n + 0});  // the next-state tiger node
    }
    bn::Network net(st);
    for (int i = 0; i < n; ++i) {
      if (a == tiger::kListen) {
        detail::fill_table(net, i, [](std::span<const int> pv, std::span<double> row) {
          detail::point_mass(row, pv[0]);
        });
      } else {
        detail::fill_table(
            net, i, [](std::span<const int>, std::span<double> row) { detail::uniform(row); });
      }
    }
    bn::Network prior = net;
    if (a == tiger::kListen) {
      auto obs_row = [](double correct) {
        return [correct](std::span<const int> pv, std::span<double> row) {
          row[pv[0]] = correct;
          row[1 - pv[0]] = 1.0 - correct;
        };
      };
      detail::fill_table(net, hear, obs_row(p.listen_accuracy));
      detail::fill_table(prior, hear, obs_row(p.prior_correct));
    } else {
      auto uniform = [](std::span<const int>, std::span<double> row) { detail::uniform(row); };
      detail::fill_table(net, hear, uniform);
      detail::fill_table(prior, hear, uniform);
    }

    bn::StructurePrior sp(n, n + m, 0.0);
    for (int j = 0; j < n + m; ++j) {
      for (int q : st.parents(j)) sp.require_edge(q, j);
    }
    std::vector<bool> learned(static_cast<std::size_t>(n + m), false);
    std::vector<double> totals(static_cast<std::size_t>(n + m), p.known_count);
    if (a == tiger::kListen) {
      for (int i = 0; i < n; ++i) {
        sp.set_edge_probability(n + i, hear, p.edge_probability);
      }
      learned[hear] = true;
      totals[hear] = p.prior_total;
    }
    detail::add_action(d, std::move(net), std::move(sp), std::move(prior), std::move(learned),
                       std::move(totals));
  }

  d.start = bn::Network(bn::TwoSliceStructure({}, in));
  for (int i = 0; i < n; ++i) {
    detail::fill_table(d.start, i,
                       [](std::span<const int>, std::span<double> row) { detail::uniform(row); });
  }

  d.reward = [p](std::span<const int> s, int a, std::span<const int>) {
    return tiger_reward(p, s[0], a);
  };
  const bool episodic = p.episodic;
  d.terminal = [episodic](std::span<const int>, int a, std::span<const int>) {
    return episodic && a != tiger::kListen;
  };
  d.prior_counts = prior_counts_from_model(d.prior_model, d.prior_totals);
  validate(d);
  return d;
}

FactoredDomain make_factored_tiger(TigerParams params) { return make_tiger(params); }

}  // namespace fbrl::domains
