#include "fbrl/domains/collision_avoidance.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "build_util.hpp"

namespace fbrl::domains {

using detail::require;

std::vector<double> obstacle_transition_row(int y, int height, double stay) {
  require(height >= 1 && y >= 0 && y < height, "obstacle_transition_row: y outside the grid");
  std::vector<double> row(static_cast<std::size_t>(height), 0.0);
  const double move = 0.5 * (1.0 - stay);
  row[y] += stay;
  row[y + 1 < height ? y + 1 : y] += move;
  row[y > 0 ? y - 1 : y] += move;
  return row;
}

std::vector<double> obstacle_observation_row(int y, int height, double sd) {
  require(height >= 1 && y >= 0 && y < height, "obstacle_observation_row: y outside the grid");
  require(sd > 0.0 && std::isfinite(sd), "obstacle_observation_row: sd must be > 0");
  // round(Z) = k  <=>  Z in [k - 1/2, k + 1/2);  P(Z < t) = erfc(-t / (sd sqrt 2)) / 2.
  auto cdf = [sd](double t) { return 0.5 * std::erfc(-t / (sd * std::sqrt(2.0))); };
  auto upper_tail = [sd](double t) { return 0.5 * std::erfc(t / (sd * std::sqrt(2.0))); };
  std::vector<double> row(static_cast<std::size_t>(height), 0.0);
  if (height == 1) {
    row[0] = 1.0;
    return row;
  }
  for (int v = 0; v < height; ++v) {
    const double lo = v - y - 0.5;
    const double hi = v - y + 0.5;
    if (v == 0) {
      row[v] = cdf(hi);  // every displacement that lands at or below the bottom
    } else if (v == height - 1) {
      row[v] = upper_tail(lo);  // ... at or above the top
    } else {
      // Difference of the nearer tails keeps the precision far from the mean.
      row[v] = hi <= 0.0 ? cdf(hi) - cdf(lo) : upper_tail(lo) - upper_tail(hi);
    }
  }
  double sum = 0.0;
  for (double q : row) sum += q;
  for (double& q : row) q /= sum;  // removes the last ulps of rounding
  return row;
}

FactoredDomain make_collision_avoidance(const CollisionAvoidanceParams& p) {
  require(p.width >= 2, "collision avoidance: width must be >= 2");
  require(p.height >= 1 && p.height % 2 == 1, "collision avoidance: height must be odd and >= 1");
  require(p.num_obstacles >= 1 && p.num_obstacles < p.width,
          "collision avoidance: num_obstacles must be in [1, width - 1]");
  require(p.obstacle_stay >= 0.0 && p.obstacle_stay <= 1.0,
          "collision avoidance: obstacle_stay outside [0, 1]");
  require(p.prior_stay >= 0.0 && p.prior_stay <= 1.0,
          "collision avoidance: prior_stay outside [0, 1]");
  require(p.observation_sd > 0.0 && std::isfinite(p.observation_sd),
          "collision avoidance: observation_sd must be > 0");
  require(p.prior_total > 0.0 && std::isfinite(p.prior_total),
          "collision avoidance: prior_total must be > 0");
  require(p.known_count > 0.0 && std::isfinite(p.known_count),
          "collision avoidance: known_count must be > 0");
  require(p.horizon >= 0, "collision avoidance: horizon must be >= 0");

  const int W = p.width;
  const int H = p.height;
  const int K = p.num_obstacles;
  const int n = 2 + K;
  const int m = K;

  FactoredDomain d;
  d.name = "collision-avoidance";
  std::vector<bn::Variable> vars{{"x", W, {}}, {"y", H, {}}};
  std::vector<bn::Variable> obs;
  for (int i = 0; i < K; ++i) {
    vars.push_back({"obstacle_y" + std::to_string(i), H, {}});
    obs.push_back({"obstacle_obs" + std::to_string(i), H, {}});
  }
  d.state_space = bn::FactoredSpace(std::move(vars));
  d.observation_space = bn::FactoredSpace(std::move(obs));
  d.num_actions = 3;
  d.action_names = {"down", "stay", "up"};
  d.discount = p.discount;
  d.reward_range = std::max({0.0, p.move_reward, p.collision_reward}) -
                   std::min({0.0, p.move_reward, p.collision_reward});
  d.horizon = p.horizon > 0 ? p.horizon : W - 1;

  std::vector<int> in{W, H};
  for (int i = 0; i < K; ++i) in.push_back(H);
  std::vector<int> out = in;
  for (int i = 0; i < K; ++i) out.push_back(H);
  const bn::TwoSliceStructure empty(in, out);

  for (int a = 0; a < 3; ++a) {
    const int move = a - 1;  // down -1, stay 0, up +1
    bn::TwoSliceStructure st = empty;
    st.set_parents(0, {0});
    st.set_parents(1, {1});
    for (int i = 0; i < K; ++i) {
      st.set_parents(2 + i, {2 + i});
      st.set_parents(n + i, {n + 2 + i});  // observation i <- obstacle_y<i>'
    }
    bn::Network net(st);
    detail::fill_table(net, 0, [](std::span<const int> pv, std::span<double> row) {
      detail::point_mass(row, std::max(pv[0] - 1, 0));
    });
    detail::fill_table(net, 1, [H, move](std::span<const int> pv, std::span<double> row) {
      detail::point_mass(row, std::clamp(pv[0] + move, 0, H - 1));
    });
    for (int i = 0; i < K; ++i) {
      detail::fill_table(net, n + i, [&](std::span<const int> pv, std::span<double> row) {
        const auto r = obstacle_observation_row(pv[0], H, p.observation_sd);
        std::copy(r.begin(), r.end(), row.begin());
      });
    }
    bn::Network prior = net;
    for (int i = 0; i < K; ++i) {
      auto transition = [H](double stay) {
        return [H, stay](std::span<const int> pv, std::span<double> row) {
          const auto r = obstacle_transition_row(pv[0], H, stay);
          std::copy(r.begin(), r.end(), row.begin());
        };
      };
      detail::fill_table(net, 2 + i, transition(p.obstacle_stay));
      detail::fill_table(prior, 2 + i, transition(p.prior_stay));
    }

    bn::StructurePrior sp(n, n + m, 0.0);
    for (int j = 0; j < n + m; ++j) {
      for (int q : st.parents(j)) sp.require_edge(q, j);
    }
    std::vector<bool> learned(static_cast<std::size_t>(n + m), false);
    std::vector<double> totals(static_cast<std::size_t>(n + m), p.known_count);
    for (int i = 0; i < K; ++i) {
      const int j = 2 + i;
      for (int q = 0; q < n; ++q) {
        if (q == j) continue;
        sp.set_edge_probability(q, j, 0.5);
      }
      learned[j] = true;
      totals[j] = p.prior_total;
    }
    detail::add_action(d, std::move(net), std::move(sp), std::move(prior), std::move(learned),
                       std::move(totals));
  }

  d.start = bn::Network(bn::TwoSliceStructure({}, in));
  for (int i = 0; i < n; ++i) {
    const int value = i == 0 ? W - 1 : H / 2;
    detail::fill_table(d.start, i, [value](std::span<const int>, std::span<double> row) {
      detail::point_mass(row, value);
    });
  }

  const double move_reward = p.move_reward;
  const double collision_reward = p.collision_reward;
  auto collided = [K](std::span<const int> s_next) {
    const int x = s_next[0];
    return x < K && s_next[1] == s_next[2 + x];
  };
  d.reward = [=](std::span<const int>, int a, std::span<const int> s_next) {
    if (collided(s_next)) return collision_reward;
    return a == collision_avoidance::kStay ? 0.0 : move_reward;
  };
  d.terminal = [=](std::span<const int>, int, std::span<const int> s_next) {
    return s_next[0] == 0 || collided(s_next);
  };
  d.prior_counts = prior_counts_from_model(d.prior_model, d.prior_totals);
  validate(d);
  return d;
}

}  // namespace fbrl::domains
