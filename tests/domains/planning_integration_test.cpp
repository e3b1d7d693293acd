// The domains plug into the planning module: POMCP on a domain's true model (through a
// 10-line wrapper around FactoredSimulator), BA-POMCP's tabular counts from the flat prior.
#include <gtest/gtest.h>

#include "fbrl/domains/collision_avoidance.hpp"
#include "fbrl/domains/simulator.hpp"
#include "fbrl/domains/tabular.hpp"
#include "fbrl/domains/tiger.hpp"
#include "fbrl/planning/ba_pomcp.hpp"
#include "fbrl/planning/model.hpp"
#include "fbrl/planning/pomcp.hpp"
#include "fbrl/planning/tabular_counts.hpp"
#include "fbrl_test.hpp"

namespace fbrl::domains {
namespace {

/// The wrapper a planning-side consumer writes: converts the result types.
struct TrueModel {
  FactoredSimulator sim;
  using State = FactoredSimulator::State;
  using Action = int;
  using Observation = std::int64_t;
  [[nodiscard]] int num_actions() const { return sim.num_actions(); }
  [[nodiscard]] double discount() const { return sim.discount(); }
  planning::StepResult<std::int64_t> step(State& s, int a, bn::Rng& rng) const {
    const auto r = sim.step(s, a, rng);
    return {r.observation, r.reward, r.terminal};
  }
  planning::RolloutStepResult rollout_step(State& s, int a, bn::Rng& rng) const {
    const auto r = sim.rollout_step(s, a, rng);
    return {r.reward, r.terminal};
  }
};
static_assert(planning::GenerativeModel<TrueModel>);
static_assert(planning::HasRolloutStep<TrueModel>);
static_assert(planning::KnownRewardTerminal<FlatRewardTerminal>);

/// A belief that knows the state exactly.
struct KnownState {
  FactoredSimulator::State state;
  void sample(FactoredSimulator::State& out, bn::Rng&) const { out = state; }
};

TEST(PlanningIntegration, PomcpOnTheTrueFactoredTiger) {
  const FactoredDomain d = make_factored_tiger();
  const TrueModel model{FactoredSimulator(d)};
  KnownState belief{model.sim.make_state()};
  model.sim.set_state(belief.state, 0);  // tiger left (feature 0 is most significant)
  planning::Pomcp<TrueModel> planner(
      model, {.exploration = d.reward_range, .max_depth = 5, .simulations = 2000});
  bn::Rng rng(testing::seed(20));
  const planning::SearchResult r = planner.search(belief, rng);
  EXPECT_EQ(r.action, tiger::kOpenRight);  // +10 now beats anything else
  EXPECT_NEAR(r.value, 10.0, 1e-9);
}

TEST(PlanningIntegration, PomcpAvoidsTheObstacle) {
  const FactoredDomain d = make_collision_avoidance();
  const TrueModel model{FactoredSimulator(d)};
  // x = 1, y = 3, obstacle at 3: staying collides unless the obstacle moves (p 0.5).
  KnownState belief{model.sim.make_state()};
  model.sim.set_state(belief.state, d.state_space.encode(std::vector<int>{1, 3, 3}));
  planning::Pomcp<TrueModel> planner(
      model, {.exploration = d.reward_range, .max_depth = 6, .simulations = 3000});
  bn::Rng rng(testing::seed(21));
  EXPECT_NE(planner.search(belief, rng).action, collision_avoidance::kStay);
}

TEST(PlanningIntegration, TabularCountsFromTheFlatPrior) {
  const FactoredDomain d = make_tiger();
  const TabularPrior prior = make_tabular_prior(d);
  const int S = static_cast<int>(prior.num_states);
  const int O = static_cast<int>(prior.num_observations);
  planning::TabularCounts counts(S, prior.num_actions, O);
  std::vector<double> trow(static_cast<std::size_t>(S)), orow(static_cast<std::size_t>(O));
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < prior.num_actions; ++a) {
      prior.transitions.scatter(prior.transition_row(s, a), trow);
      counts.set_transition_row(s, a, trow);
      prior.observations.scatter(prior.observation_row(a, s), orow);
      counts.set_observation_row(a, s, orow);
    }
  }
  EXPECT_DOUBLE_EQ(counts.observation_probability(tiger::kListen, 0, 0), 0.6);
  EXPECT_DOUBLE_EQ(counts.transition_probability(1, tiger::kListen, 1), 1.0);
  EXPECT_DOUBLE_EQ(counts.transition_probability(1, tiger::kOpenLeft, 0), 0.5);
  const planning::BaPomdp<FlatRewardTerminal> ba(S, prior.num_actions, O, d.discount,
                                                 FlatRewardTerminal(d));
  planning::BaParticle particle{0, counts};
  bn::Rng rng(testing::seed(22));
  const double w = ba.propagate(particle, tiger::kListen, 0, rng);
  EXPECT_DOUBLE_EQ(w, 0.6);  // counts before the update
  EXPECT_DOUBLE_EQ(particle.counts.observation_count(tiger::kListen, 0, 0), 7.0);
  EXPECT_EQ(ba.known().reward(0, tiger::kOpenLeft, 1), -100.0);
  EXPECT_TRUE(ba.known().terminal(0, tiger::kOpenLeft, 1));
}

}  // namespace
}  // namespace fbrl::domains
