// POMCP on the example Tiger: root values against the exact finite-horizon values, chosen actions
// against the optimal policy, and the arena mechanics (tree reuse, hash-indexed children, legal
// actions, budgets).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "exact_pomdp.hpp"
#include "fbrl/planning/model.hpp"
#include "fbrl/planning/pomcp.hpp"
#include "fbrl/planning/tiger_example.hpp"
#include "fbrl_test.hpp"

namespace fbrl::planning {
namespace {

using examples::Tiger;
using examples::TigerBelief;

static_assert(GenerativeModel<Tiger>);
static_assert(HasRolloutStep<Tiger>);
static_assert(!HasEndSimulation<Tiger>);
static_assert(!HasLegalActions<Tiger>);
static_assert(kExactObservationKeys<Tiger>);
static_assert(StateSampler<TigerBelief, int>);
static_assert(StateSampler<const TigerBelief, int>);
static_assert(RolloutPolicy<UniformRollout, Tiger>);

testing::FlatPomdp flat_tiger(const Tiger& t) {
  testing::FlatPomdp m;
  m.num_states = 2;
  m.num_actions = 3;
  m.num_observations = 2;
  m.discount = t.discount();
  m.transition = [](int s, int a, int s2) { return Tiger::transition(s, a, s2); };
  m.observation = [t](int a, int s2, int o) { return t.observation(a, s2, o); };
  m.reward = [](int s, int a, int) { return Tiger::reward(s, a); };
  m.terminal_action = [t](int a) { return t.terminal(a); };
  return m;
}

TEST(TigerExact, KnownSmallHorizonValues) {
  const Tiger tiger(0.95);
  const auto m = flat_tiger(tiger);
  // h = 1 at b = 0.5: listen -1 beats opening (0.5 * 10 - 0.5 * 100 = -45).
  const auto q1 = testing::exact_q(m, {0.5, 0.5}, 1);
  EXPECT_DOUBLE_EQ(q1[0], -45.0);
  EXPECT_DOUBLE_EQ(q1[1], -45.0);
  EXPECT_DOUBLE_EQ(q1[2], -1.0);
  // h = 2: listen, then open the door away from the heard side if that pays:
  // after "hear left" b(right) = 0.15: open right = 0.85 * 10 - 0.15 * 100 = -6.5 < listen -1,
  // so V_2 = -1 + 0.95 * (-1) = -1.95.
  EXPECT_NEAR(testing::exact_value(m, {0.5, 0.5}, 2), -1.95, 1e-12);
}

// Beliefs reached by listening: P(right) after k "hear left" (0.5, 0.15, 0.0302, 0.0055).
std::vector<double> listening_beliefs() {
  std::vector<double> b{0.5};
  for (int k = 0; k < 3; ++k) {
    const double r = b.back() * 0.15;
    const double l = (1 - b.back()) * 0.85;
    b.push_back(r / (r + l));
  }
  return b;
}

// The error bound of a POMCP root value after n = 1e5 simulations on a <= 4-step Tiger, c = 110:
//  - Monte-Carlo noise: returns lie in [-104, 10], so their standard deviation is <= 57 and the
//    mean of the n returns through the best action is within 5 sigma / sqrt(n) = 0.9;
//  - exploration bias: UCB1 spends O(c^2 ln n / gap^2) visits on an action with a gap, so the
//    mean at a node is biased low by O(c^2 ln n / (gap n)) per level: with the smallest gaps
//    here (~10) about 0.15 per level at the root, more deeper where n is smaller; we allow 0.6.
constexpr double kValueTolerance = 1.5;

struct TigerCase {
  double p_right;
  int horizon;
  double exact;
  std::vector<double> q;
};

std::vector<TigerCase> tiger_cases(const testing::FlatPomdp& m, int max_horizon) {
  std::vector<TigerCase> cases;
  for (double p : listening_beliefs()) {
    for (int h = 1; h <= max_horizon; ++h) {
      cases.push_back(
          {p, h, testing::exact_value(m, {1 - p, p}, h), testing::exact_q(m, {1 - p, p}, h)});
    }
  }
  return cases;
}

// The optimal action when it beats every other by at least `margin`, else -1 (tied).
int clear_optimum(const std::vector<double>& q, double margin) {
  const auto best = std::max_element(q.begin(), q.end()) - q.begin();
  for (std::size_t a = 0; a < q.size(); ++a) {
    if (static_cast<std::ptrdiff_t>(a) != best && q[a] > q[static_cast<std::size_t>(best)] - margin)
      return -1;
  }
  return static_cast<int>(best);
}

SearchResult search_tiger(const Tiger& tiger, double p_right, int horizon, std::int64_t sims,
                          bn::Rng& rng) {
  PomcpOptions options;
  options.exploration = 110.0;
  options.max_depth = horizon;
  options.simulations = sims;
  Pomcp planner(tiger, options);
  TigerBelief belief{p_right};
  return planner.search(belief, rng);
}

// Episodic Tiger (opening ends the episode), horizons 1..4, four beliefs: the root value
// converges to V_h(b) and the chosen action is the optimum wherever it is not tied.
TEST(Pomcp, EpisodicTigerRootValuesConvergeToExactValues) {
  const Tiger tiger(0.95, /*continuing=*/false);
  const auto m = flat_tiger(tiger);
  bn::Rng rng(fbrl::testing::seed(1));
  double error_small = 0.0;
  double error_large = 0.0;
  int checked_actions = 0;
  for (const auto& c : tiger_cases(m, 4)) {
    const auto small = search_tiger(tiger, c.p_right, c.horizon, 2000, rng);
    const auto large = search_tiger(tiger, c.p_right, c.horizon, 100000, rng);
    error_small += std::abs(small.value - c.exact);
    error_large += std::abs(large.value - c.exact);
    EXPECT_NEAR(large.value, c.exact, kValueTolerance)
        << "P(right) " << c.p_right << " horizon " << c.horizon;
    const int optimum = clear_optimum(c.q, 0.5);
    if (optimum >= 0) {
      ++checked_actions;
      EXPECT_EQ(large.action, optimum) << "P(right) " << c.p_right << " horizon " << c.horizon;
    }
  }
  // Convergence as the budget grows: the summed error over the 16 cases shrinks.
  EXPECT_LT(error_large, error_small);
  EXPECT_GE(checked_actions, 12);
}

// Continuing Tiger (opening resets the tiger), horizons 1..3. At horizon 4 and confident
// beliefs POMCP with c = 110 is known to lock in: after an open, the reset belief's subtree is
// explored heavily (each open there costs ~45), the open looks bad, and UCB's log bonus needs
// far more than 1e5 simulations to revisit it (see docs/planning.md); so the test stops at 3.
TEST(Pomcp, ContinuingTigerRootValuesConvergeToExactValues) {
  const Tiger tiger(0.95, /*continuing=*/true);
  const auto m = flat_tiger(tiger);
  bn::Rng rng(fbrl::testing::seed(2));
  for (const auto& c : tiger_cases(m, 3)) {
    const auto r = search_tiger(tiger, c.p_right, c.horizon, 100000, rng);
    EXPECT_NEAR(r.value, c.exact, kValueTolerance)
        << "P(right) " << c.p_right << " horizon " << c.horizon;
    const int optimum = clear_optimum(c.q, 0.5);
    if (optimum >= 0) {
      EXPECT_EQ(r.action, optimum) << "P(right) " << c.p_right << " horizon " << c.horizon;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Arena mechanics.

// Tiger whose listen observation carries 25 noise values: 50 observations, so an action's
// children outgrow the linked list and go through the hash index.
struct WideTiger {
  using State = int;
  using Action = int;
  using Observation = int;
  Tiger tiger{0.95, true};
  [[nodiscard]] int num_actions() const { return 3; }
  [[nodiscard]] double discount() const { return 0.95; }
  StepResult<int> step(int& s, int a, bn::Rng& rng) const {
    const auto r = tiger.step(s, a, rng);
    return {r.observation * 25 + static_cast<int>(rng.below(25)), r.reward, r.terminal};
  }
};

// The same model with an observation type that is not an index: a struct with std::hash (good,
// or constant so that every key collides).
struct Heard {
  int value = 0;
  friend bool operator==(const Heard&, const Heard&) = default;
};
struct CollidingHeard {
  int value = 0;
  friend bool operator==(const CollidingHeard&, const CollidingHeard&) = default;
};

}  // namespace
}  // namespace fbrl::planning

template <>
struct std::hash<fbrl::planning::Heard> {
  std::size_t operator()(const fbrl::planning::Heard& h) const noexcept {
    return std::hash<int>{}(h.value * 7919);
  }
};
template <>
struct std::hash<fbrl::planning::CollidingHeard> {
  std::size_t operator()(const fbrl::planning::CollidingHeard&) const noexcept { return 42; }
};

namespace fbrl::planning {
namespace {

template <class O>
struct WideTigerAs {
  using State = int;
  using Action = int;
  using Observation = O;
  WideTiger wide;
  [[nodiscard]] int num_actions() const { return 3; }
  [[nodiscard]] double discount() const { return 0.95; }
  StepResult<O> step(int& s, int a, bn::Rng& rng) const {
    const auto r = wide.step(s, a, rng);
    return {O{r.observation}, r.reward, r.terminal};
  }
};

static_assert(GenerativeModel<WideTigerAs<Heard>>);
static_assert(!kExactObservationKeys<WideTigerAs<Heard>>);

template <class M>
SearchResult wide_search(std::uint64_t seed, std::size_t* nodes = nullptr) {
  const M model{};
  PomcpOptions options;
  options.exploration = 110.0;
  options.max_depth = 12;
  options.simulations = 4000;
  Pomcp planner(model, options);
  TigerBelief belief{0.5};
  bn::Rng rng(seed);
  auto r = planner.search(belief, rng);
  if (nodes != nullptr) *nodes = planner.num_nodes();
  return r;
}

// Exact keys, hashed struct keys and all-colliding struct keys build the same tree: with the
// same seed they consume the same draws and give identical statistics.
TEST(PomcpArena, ObservationKeyingDoesNotChangeTheSearch) {
  const std::uint64_t seed = fbrl::testing::seed(10);
  std::size_t nodes_int = 0;
  std::size_t nodes_hashed = 0;
  std::size_t nodes_colliding = 0;
  const auto a = wide_search<WideTiger>(seed, &nodes_int);
  const auto b = wide_search<WideTigerAs<Heard>>(seed, &nodes_hashed);
  const auto c = wide_search<WideTigerAs<CollidingHeard>>(seed, &nodes_colliding);
  EXPECT_GT(nodes_int, 1000u);  // wide enough that the hash index is in use
  EXPECT_EQ(nodes_int, nodes_hashed);
  EXPECT_EQ(nodes_int, nodes_colliding);
  EXPECT_EQ(a.visits, b.visits);
  EXPECT_EQ(a.values, b.values);
  EXPECT_EQ(a.visits, c.visits);
  EXPECT_EQ(a.values, c.values);
  EXPECT_EQ(a.action, b.action);
}

Pomcp<Tiger> reusable_planner(const Tiger& tiger, bool reuse) {
  PomcpOptions options;
  options.exploration = 110.0;
  options.max_depth = 20;
  options.simulations = 3000;
  options.reuse_tree = reuse;
  return Pomcp(tiger, options);
}

// N(root, a) = sum over o of N(child o) + one visit per child creation (the simulation that
// created a child ended in its rollout, before selecting an action there).
TEST(PomcpArena, TreeReuseKeepsTheSubtreeStatistics) {
  const Tiger tiger(0.95, true);
  TigerBelief belief{0.5};
  const std::uint64_t seed = fbrl::testing::seed(11);
  std::int64_t kept = 0;
  std::int64_t action_visits = 0;
  for (int o = 0; o < 2; ++o) {
    auto planner = reusable_planner(tiger, true);
    bn::Rng rng(seed);
    const auto r = planner.search(belief, rng);
    // The most visited action: both of its observations have a child (each has p >= 0.15).
    const int a =
        static_cast<int>(std::max_element(r.visits.begin(), r.visits.end()) - r.visits.begin());
    action_visits = r.visits[static_cast<std::size_t>(a)];
    ASSERT_GE(action_visits, 1000);
    ASSERT_TRUE(planner.advance(a, o));
    bn::Rng rng2(seed + 1);
    PomcpOptions one = planner.options();
    one.simulations = 1;
    planner.set_options(one);
    const auto next = planner.search(belief, rng2);
    EXPECT_EQ(next.simulations, 1);
    kept += next.root_visits - 1;
    EXPECT_LT(planner.num_nodes(), r.nodes);
  }
  EXPECT_EQ(kept + 2, action_visits);

  // Without reuse, or for an (action, observation) never simulated, the tree is cleared.
  auto planner = reusable_planner(tiger, false);
  bn::Rng rng(seed);
  (void)planner.search(belief, rng);
  EXPECT_FALSE(planner.advance(Tiger::kListen, 0));
  EXPECT_EQ(planner.num_nodes(), 0u);
  auto reuse = reusable_planner(tiger, true);
  (void)reuse.search(belief, rng);
  EXPECT_FALSE(reuse.advance(Tiger::kListen, 7));
  EXPECT_EQ(reuse.num_nodes(), 0u);
  const auto fresh = reuse.search(belief, rng);
  EXPECT_EQ(fresh.root_visits, 3000);
}

// Tiger where opening the left door is not allowed, counting how often a step opens it.
struct NoLeftTiger {
  using State = int;
  using Action = int;
  using Observation = int;
  Tiger tiger{0.95, true};
  int* left_opened = nullptr;
  [[nodiscard]] int num_actions() const { return 3; }
  [[nodiscard]] double discount() const { return 0.95; }
  [[nodiscard]] bool is_legal(int, int a) const { return a != Tiger::kOpenLeft; }
  StepResult<int> step(int& s, int a, bn::Rng& rng) const {
    if (a == Tiger::kOpenLeft) ++*left_opened;
    return tiger.step(s, a, rng);
  }
};
static_assert(HasLegalActions<NoLeftTiger>);

TEST(PomcpArena, IllegalActionsAreNeverSimulated) {
  int left_opened = 0;
  const NoLeftTiger model{Tiger{0.95, true}, &left_opened};
  PomcpOptions options;
  options.exploration = 110.0;
  options.max_depth = 10;
  options.simulations = 2000;
  Pomcp planner(model, options);
  // The tiger is surely right: opening left would be best, but it is illegal.
  TigerBelief belief{0.0};
  bn::Rng rng(fbrl::testing::seed(12));
  const auto r = planner.search(belief, rng);
  EXPECT_EQ(left_opened, 0);
  EXPECT_EQ(r.visits[Tiger::kOpenLeft], 0);
  EXPECT_NE(r.action, Tiger::kOpenLeft);
}

struct CountingRollout {
  int* calls;
  int operator()(const Tiger&, int, bn::Rng&) const {
    ++*calls;
    return Tiger::kListen;
  }
};
static_assert(RolloutPolicy<CountingRollout, Tiger>);

TEST(PomcpArena, BudgetsNodeCapAndRolloutPolicy) {
  const Tiger tiger(0.95, true);
  TigerBelief belief{0.5};
  bn::Rng rng(fbrl::testing::seed(13));
  int calls = 0;
  PomcpOptions options;
  options.exploration = 110.0;
  options.max_depth = 10;
  options.simulations = 500;
  options.max_nodes = 25;
  Pomcp<Tiger, CountingRollout> capped(tiger, options, CountingRollout{&calls});
  const auto r = capped.search(belief, rng);
  EXPECT_EQ(r.simulations, 500);
  EXPECT_LE(r.nodes, 25u);
  EXPECT_GT(calls, 500);  // every simulation past the cap ends in a (multi-step) rollout

  // A time budget alone: runs until the deadline (no assertion on speed, only that it stops).
  options.max_nodes = 0;
  options.simulations = 0;
  options.time_limit_seconds = 0.01;
  Pomcp timed(tiger, options);
  EXPECT_GT(timed.search(belief, rng).simulations, 0);
  // A deadline already past: exactly one simulation (the budget is checked after the first),
  // a searched action, no NaN.
  options.time_limit_seconds = 1e-12;
  Pomcp expired(tiger, options);
  const auto one = expired.search(belief, rng);
  EXPECT_EQ(one.simulations, 1);
  EXPECT_EQ(one.root_visits, 1);
  EXPECT_GE(one.action, 0);
  EXPECT_LT(one.action, 3);
  EXPECT_TRUE(std::isfinite(one.value));
}

// The CPU-time budget (thread CPU time; no assertion on speed): a spent budget stops after the
// first simulation; a budget of 20 ms stops at a check (1 + a multiple of 32 simulations) once
// the thread has used at least that much CPU; a simulation budget with a large CPU budget is
// exact.
TEST(PomcpArena, CpuTimeBudgetStopsTheSearch) {
  const Tiger tiger;
  TigerBelief belief(0.5);
  bn::Rng rng(fbrl::testing::seed(41));
  PomcpOptions options;
  options.exploration = 110.0;
  options.max_depth = 10;
  options.simulations = 0;
  options.cpu_time_limit_seconds = 1e-12;
  Pomcp spent(tiger, options);
  EXPECT_EQ(spent.search(belief, rng).simulations, 1);

  options.cpu_time_limit_seconds = 0.02;
  Pomcp timed(tiger, options);
  const double before = thread_cpu_seconds();
  const auto r = timed.search(belief, rng);
  const double used = thread_cpu_seconds() - before;
  EXPECT_GE(used, 0.02);
  EXPECT_EQ(r.simulations % 32, 1);

  options.simulations = 777;
  options.cpu_time_limit_seconds = 1e6;
  Pomcp counted(tiger, options);
  EXPECT_EQ(counted.search(belief, rng).simulations, 777);

  options.simulations = 0;
  options.cpu_time_limit_seconds = 0.0;
  EXPECT_THROW(Pomcp(tiger, options), InvalidArgument);  // no budget at all
  options.cpu_time_limit_seconds = std::nan("");
  EXPECT_THROW(Pomcp(tiger, options), InvalidArgument);
}

// One action, reward 1 per step, and an observation that is new at every step (62 random bits):
// the model where POMCP's tree cannot grow below the root's action without widening.
struct FreshObservations {
  using State = int;
  using Action = int;
  using Observation = std::int64_t;
  [[nodiscard]] int num_actions() const { return 1; }
  [[nodiscard]] double discount() const { return 1.0; }
  StepResult<std::int64_t> step(int&, int, bn::Rng& rng) const {
    return {static_cast<std::int64_t>(rng.below(std::uint64_t{1} << 62)), 1.0, false};
  }
};
struct ZeroBelief {
  void sample(int& s, bn::Rng&) const { s = 0; }
};

// Observation widening keeps C <= k N^alpha children per action node. At depth 2 every node
// below the root is a leaf, so the tree has 1 + C nodes, where C follows the documented rule:
// simulation n (N = n visits before it) adds its (new) observation while C <= k n^alpha, and
// otherwise goes on into an existing child. Without widening every simulation adds a child.
// The chance that two of 300 draws of 62 bits collide is below 300^2 / 2^63, about 1e-14.
TEST(PomcpArena, ObservationWideningBoundsTheChildrenOfAnActionNode) {
  const FreshObservations model;
  ZeroBelief belief;
  PomcpOptions options;
  options.max_depth = 2;
  options.simulations = 300;
  bn::Rng rng(fbrl::testing::seed(47));
  EXPECT_EQ(Pomcp(model, options).search(belief, rng).nodes, 301u);
  for (const auto& [k, alpha] : {std::pair{1.0, 0.5}, std::pair{2.0, 0.25}, std::pair{1e-9, 0.5}}) {
    options.observation_widening = k;
    options.observation_widening_exponent = alpha;
    std::size_t children = 0;
    for (int n = 0; n < 300; ++n) {
      if (static_cast<double>(children) <= k * std::pow(static_cast<double>(n), alpha)) {
        ++children;
      }
    }
    Pomcp planner(model, options);
    const auto r = planner.search(belief, rng);
    EXPECT_EQ(r.nodes, 1 + children) << "k = " << k << ", alpha = " << alpha;
    EXPECT_EQ(r.root_visits, 300);
    EXPECT_DOUBLE_EQ(r.value, 2.0);  // every simulation, widened or not, takes two steps
  }
  options.observation_widening = -1.0;
  EXPECT_THROW(Pomcp(model, options), InvalidArgument);
  options.observation_widening = 1.0;
  options.observation_widening_exponent = 1.5;
  EXPECT_THROW(Pomcp(model, options), InvalidArgument);
}

TEST(PomcpArena, RejectsBadOptions) {
  const Tiger tiger;
  PomcpOptions bad;
  bad.exploration = -1.0;
  EXPECT_THROW(Pomcp(tiger, bad), InvalidArgument);
  bad = {};
  bad.max_depth = 0;
  EXPECT_THROW(Pomcp(tiger, bad), InvalidArgument);
  bad = {};
  bad.simulations = 0;
  EXPECT_THROW(Pomcp(tiger, bad), InvalidArgument);
  Pomcp ok(tiger);
  TigerBelief belief;
  bn::Rng rng(1);
  EXPECT_THROW((void)ok.search(belief, rng, 0), InvalidArgument);
}

}  // namespace
}  // namespace fbrl::planning
