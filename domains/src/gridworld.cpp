#include "fbrl/domains/gridworld.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "build_util.hpp"

namespace fbrl::domains {

using detail::require;

namespace {

void require_size(int size) {
  require(size >= 3 && size <= 1000,
          "gridworld: size " + std::to_string(size) + " outside [3, 1000]");
}

}  // namespace

std::vector<Cell> gridworld_goals(int size) {
  require_size(size);
  const int edge = size - 1;
  const int first = size < 5 ? size - 2 : (size < 7 ? size - 3 : size - 4);
  std::vector<Cell> goals;
  for (int i = first; i <= size - 2; ++i) {
    goals.push_back({i, edge});
    goals.push_back({edge, i});
  }
  goals.push_back({edge, edge});
  if (size > 3) goals.push_back({edge - 1, edge - 1});
  if (size > 6) {
    goals.push_back({edge - 2, edge - 1});
    goals.push_back({edge - 1, edge - 2});
  }
  return goals;
}

std::vector<Cell> gridworld_traps(int size) {
  require_size(size);
  const int edge = size - 1;
  if (size == 3) return {{1, 1}};
  if (size < 7) return {{edge - 1, edge - 2}, {edge - 2, edge - 1}};
  return {{1, 1}, {edge - 1, edge - 3}, {edge - 3, edge - 1}, {edge - 2, edge - 2}};
}

std::vector<double> gridworld_observation_row(int pos, int size) {
  require_size(size);
  require(pos >= 0 && pos < size, "gridworld_observation_row: position outside the grid");
  // Displacement distribution: P(0) = 0.8, P(i) = 0.2 * 0.5^i (i = 1..N-2), P(N-1) = P(N-2).
  std::vector<double> disp(static_cast<std::size_t>(size), 0.0);
  disp[0] = 0.8;
  for (int i = 1; i <= size - 2; ++i) disp[i] = 0.2 * std::pow(0.5, i);
  disp[size - 1] = disp[size - 2];
  std::vector<double> row(static_cast<std::size_t>(size), 0.0);
  row[pos] += disp[0];
  for (int i = 1; i < size; ++i) {
    row[std::min(pos + i, size - 1)] += 0.5 * disp[i];
    row[std::max(pos - i, 0)] += 0.5 * disp[i];
  }
  return row;
}

FactoredDomain make_gridworld(const GridworldParams& p) {
  require_size(p.size);
  require(p.success >= 0.0 && p.success <= 1.0, "gridworld: success outside [0, 1]");
  require(p.trap_success >= 0.0 && p.trap_success <= 1.0, "gridworld: trap_success outside [0, 1]");
  require(p.prior_success >= 0.0 && p.prior_success <= 1.0,
          "gridworld: prior_success outside [0, 1]");
  require(p.prior_total > 0.0 && std::isfinite(p.prior_total),
          "gridworld: prior_total must be > 0");
  require(p.known_count > 0.0 && std::isfinite(p.known_count),
          "gridworld: known_count must be > 0");
  require(p.horizon >= 1, "gridworld: horizon must be >= 1");

  const int N = p.size;
  const std::vector<Cell> goals = gridworld_goals(N);
  const std::vector<Cell> traps = gridworld_traps(N);
  const int G = static_cast<int>(goals.size());
  const int n = 3;
  const int m = 3;

  FactoredDomain d;
  d.name = "gridworld";
  d.state_space = bn::FactoredSpace({{"x", N, {}}, {"y", N, {}}, {"goal", G, {}}});
  d.observation_space =
      bn::FactoredSpace({{"x_obs", N, {}}, {"y_obs", N, {}}, {"goal_obs", G, {}}});
  d.num_actions = 4;
  d.action_names = {"up", "right", "down", "left"};
  d.discount = p.discount;
  d.reward_range = std::abs(p.goal_reward);
  d.horizon = p.horizon;

  const std::vector<int> in{N, N, G};
  const std::vector<int> out{N, N, G, N, N, G};
  const bn::TwoSliceStructure empty(in, out);
  auto is_trap = [&traps](int x, int y) {
    return std::find(traps.begin(), traps.end(), Cell{x, y}) != traps.end();
  };
  constexpr int kDx[4] = {0, 1, 0, -1};
  constexpr int kDy[4] = {1, 0, -1, 0};

  for (int a = 0; a < 4; ++a) {
    bn::TwoSliceStructure st = empty;
    st.set_parents(0, {0, 1});
    st.set_parents(1, {0, 1});
    st.set_parents(2, {2});
    st.set_parents(3, {3});  // x_obs <- x'
    st.set_parents(4, {4});  // y_obs <- y'
    st.set_parents(5, {5});  // goal_obs <- goal'
    bn::Network net(st);
    // Coordinate `axis` (0 = x, 1 = y) of s' given (x, y) with a move success probability.
    auto coordinate = [&, a](int axis, bool with_traps, double success) {
      return [&, a, axis, with_traps, success](std::span<const int> pv, std::span<double> row) {
        const int x = pv[0];
        const int y = pv[1];
        const int from = axis == 0 ? x : y;
        const int delta = axis == 0 ? kDx[a] : kDy[a];
        const int to = std::clamp(from + delta, 0, N - 1);
        const double q = with_traps && is_trap(x, y) ? p.trap_success : success;
        row[to] += q;
        row[from] += 1.0 - q;
      };
    };
    auto identity = [](std::span<const int> pv, std::span<double> row) {
      detail::point_mass(row, pv[0]);
    };
    auto localizer = [N](std::span<const int> pv, std::span<double> row) {
      const auto r = gridworld_observation_row(pv[0], N);
      std::copy(r.begin(), r.end(), row.begin());
    };
    detail::fill_table(net, 2, identity);
    detail::fill_table(net, 3, localizer);
    detail::fill_table(net, 4, localizer);
    detail::fill_table(net, 5, identity);
    bn::Network prior = net;
    detail::fill_table(net, 0, coordinate(0, true, p.success));
    detail::fill_table(net, 1, coordinate(1, true, p.success));
    detail::fill_table(prior, 0, coordinate(0, false, p.prior_success));
    detail::fill_table(prior, 1, coordinate(1, false, p.prior_success));

    bn::StructurePrior sp(n, n + m, 0.0);
    for (int j = 0; j < n + m; ++j) {
      for (int q : st.parents(j)) sp.require_edge(q, j);
    }
    std::vector<bool> learned(static_cast<std::size_t>(n + m), false);
    std::vector<double> totals(static_cast<std::size_t>(n + m), p.known_count);
    for (int j = 0; j < 2; ++j) {
      sp.set_edge_probability(2, j, 0.5);  // goal -> x' / y'
      learned[j] = true;
      totals[j] = p.prior_total;
    }
    detail::add_action(d, std::move(net), std::move(sp), std::move(prior), std::move(learned),
                       std::move(totals));
  }

  d.start = bn::Network(bn::TwoSliceStructure({}, in));
  auto origin = [](std::span<const int>, std::span<double> row) { detail::point_mass(row, 0); };
  detail::fill_table(d.start, 0, origin);
  detail::fill_table(d.start, 1, origin);
  detail::fill_table(d.start, 2,
                     [](std::span<const int>, std::span<double> row) { detail::uniform(row); });

  const double goal_reward = p.goal_reward;
  auto at_goal = [goals](std::span<const int> s) {
    const Cell& g = goals[static_cast<std::size_t>(s[2])];
    return s[0] == g.x && s[1] == g.y;
  };
  d.reward = [=](std::span<const int> s, int, std::span<const int>) {
    return at_goal(s) ? goal_reward : 0.0;
  };
  d.terminal = [=](std::span<const int> s, int, std::span<const int>) { return at_goal(s); };
  // Rollout knowledge: the moves that bring the agent closer to its goal (none on the goal,
  // where any action ends the episode).
  d.preferred_actions = [goals](std::span<const int> s, std::span<int> actions) {
    const Cell& g = goals[static_cast<std::size_t>(s[2])];
    int count = 0;
    if (g.y > s[1]) actions[static_cast<std::size_t>(count++)] = gridworld::kUp;
    if (g.x > s[0]) actions[static_cast<std::size_t>(count++)] = gridworld::kRight;
    if (g.y < s[1]) actions[static_cast<std::size_t>(count++)] = gridworld::kDown;
    if (g.x < s[0]) actions[static_cast<std::size_t>(count++)] = gridworld::kLeft;
    return count;
  };
  d.prior_counts = prior_counts_from_model(d.prior_model, d.prior_totals);
  validate(d);
  return d;
}

}  // namespace fbrl::domains
