// Rollout policies (rollout.hpp): the preferred actions of RockSample and Gridworld are legal and
// do what their rules say in every state; the leaf estimate of each policy (the mean return of
// rollouts) matches the exact expectation computed by enumerating a tiny model's transitions.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "fbrl/bn/random.hpp"
#include "fbrl/domains/factored_domain.hpp"
#include "fbrl/domains/gridworld.hpp"
#include "fbrl/domains/rocksample.hpp"
#include "fbrl/domains/tiger.hpp"
#include "fbrl/planning/agents.hpp"
#include "fbrl/planning/factored_model.hpp"
#include "fbrl/planning/pomcp.hpp"
#include "fbrl/planning/rollout.hpp"
#include "fbrl_test.hpp"

namespace fbrl::planning {
namespace {

using domains::FactoredDomain;

// Calls f(state) for every joint state of the domain (features decoded from each flat index),
// up to the first failure.
template <class F>
void for_each_state(const FactoredDomain& d, F&& f) {
  std::vector<int> s(static_cast<std::size_t>(d.num_state_features()));
  for (std::int64_t i = 0; i < d.state_space.size() && !::testing::Test::HasFailure(); ++i) {
    d.state_space.decode(i, s);
    f(std::span<const int>(s));
  }
}

// The preferred actions of the domain at s, through the planner's policy on the true model.
std::vector<int> preferred_of(DomainRollout& policy, const FactoredModel& model,
                              FactoredModel::State& st, std::span<const int> s) {
  std::copy(s.begin(), s.end(), st.values.begin());
  const std::span<const int> p = policy.preferred(model, st);
  return {p.begin(), p.end()};
}

TEST(RolloutPolicies, Registry) {
  EXPECT_EQ(parse_rollout_kind("uniform"), RolloutKind::uniform);
  EXPECT_EQ(parse_rollout_kind("preferred"), RolloutKind::preferred);
  for (std::string_view name : rollout_names())
    EXPECT_EQ(to_string(parse_rollout_kind(name)), name);
  EXPECT_THROW((void)parse_rollout_kind("greedy"), InvalidArgument);
  // A domain without preferred actions refuses the policy, naming itself.
  const FactoredDomain tiger = domains::make_tiger();
  try {
    (void)DomainRollout::of(RolloutKind::preferred, tiger);
    ADD_FAILURE() << "tiger accepted the preferred rollout";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("'" + tiger.name + "'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("preferred"), std::string::npos) << e.what();
  }
  EXPECT_EQ(DomainRollout::of(RolloutKind::uniform, tiger).kind(), RolloutKind::uniform);
}

// Every state of RockSample(7, 8): the preferred actions are valid indices without repeats; a
// good rock under the robot is sampled; otherwise every preferred move gets closer to a good rock
// (never into a wall), and with no good rock left the only one is east (towards the exit).
TEST(RolloutPolicies, RockSamplePreferredActionsAreLegalAndFollowTheRules) {
  const FactoredDomain d = domains::make_rocksample();
  const auto rocks = domains::rocksample_layout(7, 8, 0);
  const FactoredModel model(factored_model_spec(d));
  DomainRollout policy = DomainRollout::of(RolloutKind::preferred, d);
  FactoredModel::State st;
  st.values.assign(static_cast<std::size_t>(model.num_nodes()), 0);
  std::int64_t states = 0;
  for_each_state(d, [&](std::span<const int> s) {
    ++states;
    const std::vector<int> p = preferred_of(policy, model, st, s);
    ASSERT_FALSE(p.empty());
    std::vector<int> sorted = p;
    std::sort(sorted.begin(), sorted.end());
    ASSERT_EQ(std::adjacent_find(sorted.begin(), sorted.end()), sorted.end());
    int here = -1;
    bool any_good = false;
    for (std::size_t i = 0; i < rocks.size(); ++i) {
      if (rocks[i].first == s[0] && rocks[i].second == s[1]) here = static_cast<int>(i);
      any_good = any_good || s[2 + i] == 1;
    }
    if (here >= 0 && s[2 + static_cast<std::size_t>(here)] == 1) {
      ASSERT_EQ(p, std::vector<int>{4});  // sample
      return;
    }
    if (!any_good) {
      ASSERT_EQ(p, std::vector<int>{2});  // east
      return;
    }
    for (int a : p) {
      ASSERT_GE(a, 0);
      ASSERT_LT(a, 4);  // a move
      const int x = s[0] + (a == 2 ? 1 : a == 3 ? -1 : 0);
      const int y = s[1] + (a == 0 ? 1 : a == 1 ? -1 : 0);
      ASSERT_TRUE(x >= 0 && x < 7 && y >= 0 && y < 7) << "a move into a wall";
      bool closer = false;
      for (std::size_t i = 0; i < rocks.size(); ++i) {
        if (s[2 + i] != 1) continue;
        closer = closer || std::abs(rocks[i].first - x) + std::abs(rocks[i].second - y) <
                               std::abs(rocks[i].first - s[0]) + std::abs(rocks[i].second - s[1]);
      }
      ASSERT_TRUE(closer) << "action " << a << " gets closer to no good rock";
    }
  });
  EXPECT_EQ(states, 49 * 256 * 4);
}

// Every state of Gridworld 5x5: each preferred move shortens the distance to the goal, and there
// is one unless the agent is on the goal.
TEST(RolloutPolicies, GridworldPreferredActionsMoveTowardsTheGoal) {
  const FactoredDomain d = domains::make_gridworld();
  const auto goals = domains::gridworld_goals(5);
  const FactoredModel model(factored_model_spec(d));
  DomainRollout policy = DomainRollout::of(RolloutKind::preferred, d);
  FactoredModel::State st;
  st.values.assign(static_cast<std::size_t>(model.num_nodes()), 0);
  for_each_state(d, [&](std::span<const int> s) {
    const std::vector<int> p = preferred_of(policy, model, st, s);
    const domains::Cell g = goals[static_cast<std::size_t>(s[2])];
    const int distance = std::abs(g.x - s[0]) + std::abs(g.y - s[1]);
    ASSERT_EQ(p.empty(), distance == 0);
    for (int a : p) {
      ASSERT_GE(a, 0);
      ASSERT_LT(a, d.num_actions);
      const int x = s[0] + (a == domains::gridworld::kRight  ? 1
                            : a == domains::gridworld::kLeft ? -1
                                                             : 0);
      const int y = s[1] + (a == domains::gridworld::kUp     ? 1
                            : a == domains::gridworld::kDown ? -1
                                                             : 0);
      ASSERT_EQ(std::abs(g.x - x) + std::abs(g.y - y), distance - 1);
    }
  });
}

// A model whose State is a flat state index (as BaPomdp's and FlatModel's are): the policy
// decodes it with the domain's state space and prefers what the domain prefers there.
struct FlatIndexModel {
  struct State {
    int state = 0;
  };
  int actions = 0;
  [[nodiscard]] int num_actions() const noexcept { return actions; }
};

TEST(RolloutPolicies, FlatStatesAreDecodedWithTheDomainsSpace) {
  const FactoredDomain d = domains::make_gridworld();
  DomainRollout policy = DomainRollout::of(RolloutKind::preferred, d);
  const FlatIndexModel flat{d.num_actions};
  std::vector<int> out(static_cast<std::size_t>(d.num_actions));
  std::int64_t differ = 0;
  for_each_state(d, [&](std::span<const int> s) {
    const int count = d.preferred_actions(s, out);
    const std::span<const int> p =
        policy.preferred(flat, FlatIndexModel::State{static_cast<int>(d.state_space.encode(s))});
    ASSERT_EQ(std::vector<int>(p.begin(), p.end()),
              std::vector<int>(out.begin(), out.begin() + count));
    differ += count != 2;
  });
  EXPECT_GT(differ, 0);
}

// The first two moments of the discounted return of a policy from s for `steps` steps, by
// enumerating the domain's true transitions (every next-state value of positive probability,
// output by output) and the policy's action distribution: uniform over `pi(s)` when it is not
// empty, else over every action.
struct Moments {
  double mean = 0.0;
  double second = 0.0;
};

// Calls f(p, after) for every next state `after` of positive probability p from state s under
// action a, enumerated output by output from the domain's true network (earlier next-state
// outputs may be parents of later ones).
template <class F>
void for_each_transition(const FactoredDomain& d, std::span<const int> s, int a, F&& f) {
  const int n = d.num_state_features();
  const bn::Network& net = d.true_model[static_cast<std::size_t>(a)];
  std::vector<int> values(static_cast<std::size_t>(d.num_nodes()), 0);
  std::copy(s.begin(), s.end(), values.begin());
  auto next = [&](auto&& self, int j, double p) -> void {
    if (j == n) {
      f(p, std::span<const int>(values.data() + n, static_cast<std::size_t>(n)));
      return;
    }
    const int config = net.structure().parent_config(j, values);
    for (int v = 0; v < net.table(j).cardinality(); ++v) {
      const double q = net.table(j).expected(config, v);
      if (q <= 0.0) continue;
      values[static_cast<std::size_t>(n + j)] = v;
      self(self, j + 1, p * q);
    }
  };
  next(next, 0, 1.0);
}

template <class Pi>
Moments exact_moments(const FactoredDomain& d, std::vector<int> s, int steps, Pi&& pi) {
  if (steps == 0) return {};
  std::vector<int> actions = pi(std::span<const int>(s));
  if (actions.empty()) {
    for (int a = 0; a < d.num_actions; ++a) actions.push_back(a);
  }
  Moments total;
  for (int a : actions) {
    const double pa = 1.0 / static_cast<double>(actions.size());
    for_each_transition(d, s, a, [&](double p, std::span<const int> after) {
      const double r = d.reward(s, a, after);
      Moments rest;
      if (!d.terminal(s, a, after)) {
        rest = exact_moments(d, std::vector<int>(after.begin(), after.end()), steps - 1, pi);
      }
      const double g = d.discount;
      total.mean += pa * p * (r + g * rest.mean);
      total.second += pa * p * (r * r + 2.0 * r * g * rest.mean + g * g * rest.second);
    });
  }
  return total;
}

// Mean of `rollouts` returns of `policy` from s (fixed seed) against the exact mean: within
// 5 standard errors sqrt(Var / rollouts), Var = E[G^2] - E[G]^2 from the enumeration (a miss
// has probability about 6e-7 under the normal approximation of the mean; by Chebyshev < 1/25).
void expect_leaf_estimate(const FactoredDomain& d, DomainRollout policy, std::vector<int> s,
                          int steps, std::uint64_t seed) {
  const FactoredModel model(factored_model_spec(d));
  DomainRollout exact_policy = policy;
  FactoredModel::State probe;
  probe.values.assign(static_cast<std::size_t>(model.num_nodes()), 0);
  const Moments m = exact_moments(d, s, steps, [&](std::span<const int> state) {
    return preferred_of(exact_policy, model, probe, state);
  });
  const double variance = m.second - m.mean * m.mean;
  constexpr int kRollouts = 20000;
  bn::Rng rng(seed);
  FactoredModel::State st;
  double sum = 0.0;
  for (int i = 0; i < kRollouts; ++i) {
    st.values.assign(static_cast<std::size_t>(model.num_nodes()), 0);
    std::copy(s.begin(), s.end(), st.values.begin());
    sum += rollout_return(model, policy, st, steps, d.discount, rng);
  }
  const double mean = sum / kRollouts;
  const double tolerance =
      5.0 * std::sqrt(std::max(variance, 0.0) / kRollouts) + 1e-9 * (1.0 + std::abs(m.mean));
  EXPECT_NEAR(mean, m.mean, tolerance) << "policy " << to_string(policy.kind()) << ", exact sd "
                                       << std::sqrt(std::max(variance, 0.0));
}

TEST(RolloutPolicies, LeafEstimatesMatchTheExactExpectation) {
  // Gridworld 3x3 (one trap, stochastic moves), goal (2, 2) from (0, 0), 6 steps.
  domains::GridworldParams gp;
  gp.size = 3;
  const FactoredDomain grid = domains::make_gridworld(gp);
  const auto goals = domains::gridworld_goals(3);
  const int corner =
      static_cast<int>(std::find(goals.begin(), goals.end(), domains::Cell{2, 2}) - goals.begin());
  ASSERT_LT(corner, static_cast<int>(goals.size()));
  for (RolloutKind kind : {RolloutKind::uniform, RolloutKind::preferred}) {
    expect_leaf_estimate(grid, DomainRollout::of(kind, grid), {0, 0, corner}, 6,
                         fbrl::testing::seed(1 + static_cast<int>(kind)));
  }
  // RockSample(3, 2) (deterministic moves; the policy's choices are the randomness): rock 0
  // good, rock 1 bad, from the start cell, 6 steps.
  domains::RockSampleParams rp;
  rp.size = 3;
  rp.rocks = 2;
  const FactoredDomain rs = domains::make_rocksample(rp);
  for (RolloutKind kind : {RolloutKind::uniform, RolloutKind::preferred}) {
    expect_leaf_estimate(rs, DomainRollout::of(kind, rs), {0, 1, 1, 0, 0}, 6,
                         fbrl::testing::seed(3 + static_cast<int>(kind)));
  }
}

// The preferred rollout of a RockSample state with a good rock reachable collects it: the
// leaf estimate is far above the uniform one (what the policy is for).
TEST(RolloutPolicies, PreferredRolloutsValueRockSampleStatesHigher) {
  const FactoredDomain rs = domains::make_rocksample();
  const FactoredModel model(factored_model_spec(rs));
  std::vector<int> s(static_cast<std::size_t>(rs.num_state_features()), 1);  // every rock good
  s[0] = 0;
  s[1] = 3;
  s.back() = 0;
  double value[2] = {0.0, 0.0};
  for (RolloutKind kind : {RolloutKind::uniform, RolloutKind::preferred}) {
    DomainRollout policy = DomainRollout::of(kind, rs);
    bn::Rng rng(fbrl::testing::seed(5));
    FactoredModel::State st;
    for (int i = 0; i < 200; ++i) {
      st.values.assign(static_cast<std::size_t>(model.num_nodes()), 0);
      std::copy(s.begin(), s.end(), st.values.begin());
      value[static_cast<int>(kind)] += rollout_return(model, policy, st, 50, rs.discount, rng);
    }
  }
  EXPECT_GT(value[1] / 200, 10.0) << value[0] / 200;  // good rocks a few steps apart, the exit
  EXPECT_LT(value[0] / 200, 5.0) << value[1] / 200;
}

// The optimal values of the fully observed problem, V(s) = max_a sum_s' p(s' | s, a) (r + discount
// [not terminal] V(s')), by value iteration over every joint state of the domain, the transitions
// enumerated output by output from its true networks (as exact_moments does). 2000 sweeps: the
// error is below discount^2000 max |r| / (1 - discount), about 1e-43 here. Also returns Q(s, a).
struct FullyObserved {
  std::vector<double> v;  // [flat state]
  std::vector<double> q;  // [flat state * actions + a]
};
FullyObserved fully_observed_values(const FactoredDomain& d) {
  const int n = d.num_state_features();
  const std::int64_t states = d.state_space.size();
  // The (probability, reward, terminal, next flat state) of every transition.
  struct Edge {
    double p;
    double r;
    bool terminal;
    std::int64_t next;
  };
  std::vector<std::vector<Edge>> edges(static_cast<std::size_t>(states * d.num_actions));
  std::vector<int> s(static_cast<std::size_t>(n));
  for (std::int64_t i = 0; i < states; ++i) {
    d.state_space.decode(i, s);
    for (int a = 0; a < d.num_actions; ++a) {
      for_each_transition(d, s, a, [&](double p, std::span<const int> after) {
        edges[static_cast<std::size_t>(i * d.num_actions + a)].push_back(
            Edge{p, d.reward(s, a, after), d.terminal(s, a, after), d.state_space.encode(after)});
      });
    }
  }
  FullyObserved out;
  out.v.assign(static_cast<std::size_t>(states), 0.0);
  out.q.assign(static_cast<std::size_t>(states * d.num_actions), 0.0);
  for (int sweep = 0; sweep < 2000; ++sweep) {
    for (std::int64_t i = 0; i < states; ++i) {
      double best = -1e300;
      for (int a = 0; a < d.num_actions; ++a) {
        double q = 0.0;
        for (const Edge& e : edges[static_cast<std::size_t>(i * d.num_actions + a)]) {
          q += e.p *
               (e.r + (e.terminal ? 0.0 : d.discount * out.v[static_cast<std::size_t>(e.next)]));
        }
        out.q[static_cast<std::size_t>(i * d.num_actions + a)] = q;
        best = std::max(best, q);
      }
      out.v[static_cast<std::size_t>(i)] = best;
    }
  }
  return out;
}

// RockSample's leaf value is the fully observed problem's optimal value: in every state of
// RockSample(3, 2) and (4, 3) (rock layouts drawn from the seed) it matches value iteration on the
// enumerated networks, through the domain's function and through the policy on the planner's
// simulated state.
TEST(RolloutPolicies, RockSampleLeafValueIsTheFullyObservedValue) {
  for (const auto& [size, rocks] : {std::pair{3, 2}, std::pair{4, 3}}) {
    domains::RockSampleParams rp;
    rp.size = size;
    rp.rocks = rocks;
    const FactoredDomain rs = domains::make_rocksample(rp);
    ASSERT_TRUE(rs.leaf_value);
    const FullyObserved exact = fully_observed_values(rs);
    const FactoredModel model(factored_model_spec(rs));
    DomainRollout policy = DomainRollout::of(RolloutKind::value, rs);
    EXPECT_EQ(policy.kind(), RolloutKind::value);
    FactoredModel::State st;
    st.values.assign(static_cast<std::size_t>(model.num_nodes()), 0);
    double largest = 0.0;
    for_each_state(rs, [&](std::span<const int> s) {
      const double v = exact.v[static_cast<std::size_t>(rs.state_space.encode(s))];
      largest = std::max(largest, v);
      ASSERT_NEAR(rs.leaf_value(s), v, 1e-9) << "RockSample(" << size << ", " << rocks << ")";
      std::copy(s.begin(), s.end(), st.values.begin());
      ASSERT_EQ(policy.leaf_value(model, st), rs.leaf_value(s));
    });
    EXPECT_GT(largest, 10.0);  // some state is worth more than the exit alone
  }
  // The other policies have no leaf value; a domain without one refuses the policy.
  const FactoredDomain tiger = domains::make_tiger();
  EXPECT_THROW((void)DomainRollout::of(RolloutKind::value, tiger), InvalidArgument);
  const FactoredDomain rs = domains::make_rocksample();
  const FactoredModel model(factored_model_spec(rs));
  FactoredModel::State st;
  st.values.assign(static_cast<std::size_t>(model.num_nodes()), 0);
  EXPECT_FALSE(DomainRollout::of(RolloutKind::preferred, rs).leaf_value(model, st).has_value());
}

// POMCP with the value policy evaluates a new leaf by the leaf value alone: from a known state of
// RockSample(3, 2) with one simulation per action (unvisited actions first), each root action's
// value is its fully observed Q(s, a) = r + discount V(s') (the moves are deterministic), and
// not a rollout's return.
TEST(RolloutPolicies, PomcpTakesTheLeafValueOfTheValuePolicy) {
  domains::RockSampleParams rp;
  rp.size = 3;
  rp.rocks = 2;
  const FactoredDomain rs = domains::make_rocksample(rp);
  const FullyObserved exact = fully_observed_values(rs);
  const FactoredModel model(factored_model_spec(rs));
  struct KnownState {
    std::vector<int> s;
    int nodes;
    void sample(FactoredModel::State& st, bn::Rng&) const {
      st.values.assign(static_cast<std::size_t>(nodes), 0);
      std::copy(s.begin(), s.end(), st.values.begin());
    }
  };
  const KnownState belief{{1, 1, 1, 1, 0}, model.num_nodes()};
  PomcpOptions options;
  options.max_depth = 20;
  options.simulations = rs.num_actions;
  Pomcp<FactoredModel, DomainRollout> planner(model, options,
                                              DomainRollout::of(RolloutKind::value, rs));
  bn::Rng rng(fbrl::testing::seed(9));
  const SearchResult r = planner.search(belief, rng);
  const std::int64_t i = rs.state_space.encode(belief.s);
  for (int a = 0; a < rs.num_actions; ++a) {
    ASSERT_EQ(r.visits[static_cast<std::size_t>(a)], 1);
    EXPECT_NEAR(r.values[static_cast<std::size_t>(a)],
                exact.q[static_cast<std::size_t>(i * rs.num_actions + a)], 1e-9)
        << "action " << a;
  }
}

}  // namespace
}  // namespace fbrl::planning
