#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "fbrl/bn/error.hpp"
#include "fbrl/domains/collision_avoidance.hpp"
#include "fbrl/domains/factored_domain.hpp"
#include "fbrl/domains/gridworld.hpp"
#include "fbrl/domains/simulator.hpp"
#include "fbrl/domains/tabular.hpp"
#include "fbrl/domains/tiger.hpp"
#include "fbrl_test.hpp"

namespace fbrl::domains {
namespace {

TEST(StructurePrior, RequiredStructure) {
  // 1 input (card 2), 2 outputs (card 2): nodes 0, 1, 2.
  bn::TwoSliceStructure shape({2}, {2, 2});
  shape.set_parents(1, {0});  // discarded
  bn::StructurePrior sp(1, 2, 0.0);
  sp.require_edge(0, 0);
  sp.set_edge_probability(0, 1, 0.25);
  sp.set_edge_probability(1, 1, 0.5);
  const bn::TwoSliceStructure req = required_structure(sp, shape);
  EXPECT_TRUE(req.has_edge(0, 0));
  EXPECT_EQ(req.num_edges(), 1);
  EXPECT_TRUE(sp.admits(req));
  bn::Rng rng(testing::seed(12));
  int both = 0;
  for (int i = 0; i < 1000; ++i) {
    const bn::TwoSliceStructure g = sample_structure(sp, shape, rng);
    ASSERT_TRUE(sp.admits(g));
    both += g.has_edge(0, 1) && g.has_edge(1, 1);
  }
  // Binomial(1000, 1/8): sd 10.5; 5 sd = 52.
  EXPECT_NEAR(both, 125, 52);
  sp.set_max_in_degree(0);
  EXPECT_THROW((void)sample_structure(sp, shape, rng), InvalidArgument);
}

TEST(StructurePrior, SampleFrequencies) {
  const FactoredDomain d = make_factored_tiger();
  bn::Rng rng(testing::seed(5));
  const int draws = 800;
  std::vector<int> hits(8, 0);
  for (int i = 0; i < draws; ++i) {
    const auto g =
        sample_structure(d.structure_prior[tiger::kListen], d.true_structure[tiger::kListen], rng);
    for (int f = 0; f < 8; ++f) hits[f] += g.has_edge(8 + f, 8);
    for (int f = 0; f < 8; ++f) ASSERT_TRUE(g.has_edge(f, f));  // required identity edges
  }
  // Binomial(800, 1/2): sd 14.1; 5 sd = 71.
  for (int h : hits) EXPECT_NEAR(h, draws / 2, 71);
}

TEST(DomainEnvironment, EpisodeOfCollisionAvoidance) {
  const FactoredDomain d = make_collision_avoidance();
  DomainEnvironment env(d);
  bn::Rng rng(testing::seed(6));
  env.reset(rng);
  EXPECT_EQ(env.state()[0], 6);
  int steps = 0;
  bool terminal = false;
  while (!terminal) {
    const ObservedStep out = env.step(collision_avoidance::kStay, rng);
    EXPECT_EQ(out.observation, env.observation_index());
    terminal = out.terminal;
    ++steps;
    EXPECT_EQ(env.state()[0], 6 - steps);
    EXPECT_GE(env.observation_index(), 0);
    EXPECT_LT(env.observation_index(), 7);
  }
  EXPECT_EQ(steps, 6);  // always ends at x = 0
  EXPECT_THROW((void)env.step(3, rng), InvalidArgument);
}

TEST(DomainEnvironment, SeededRunsRepeat) {
  const FactoredDomain d = make_gridworld();
  auto run = [&](std::uint64_t seed) {
    DomainEnvironment env(d);
    bn::Rng rng(seed);
    std::vector<std::int64_t> trace;
    env.reset(rng);
    for (int t = 0; t < 50; ++t) {
      const auto out = env.step(static_cast<int>(rng.below(4)), rng);
      trace.push_back(env.state_index());
      trace.push_back(env.observation_index());
      if (out.terminal) env.reset(rng);
    }
    return trace;
  };
  EXPECT_EQ(run(testing::seed(7)), run(testing::seed(7)));
  EXPECT_NE(run(testing::seed(7)), run(testing::seed(8)));
}

TEST(FactoredSimulator, MatchesTheEnvironmentAndFlatFunctions) {
  const FactoredDomain d = make_gridworld();
  const FactoredSimulator sim(d);
  const FlatRewardTerminal flat(d);
  EXPECT_EQ(sim.num_actions(), 4);
  EXPECT_DOUBLE_EQ(sim.discount(), 0.95);
  // The same seed drives the environment and the simulator through the same draws.
  DomainEnvironment env(d);
  bn::Rng rng_env(testing::seed(9));
  bn::Rng rng_sim(testing::seed(9));
  env.reset(rng_env);
  FactoredSimulator::State s = sim.make_state();
  sim.sample_start(s, rng_sim);
  for (int t = 0; t < 40; ++t) {
    const int a = t % 4;
    const std::int64_t before = sim.state_index(s);
    const ObservedStep e = env.step(a, rng_env);
    const FactoredSimulator::StepResult r = sim.step(s, a, rng_sim);
    ASSERT_EQ(e.observation, r.observation);
    ASSERT_EQ(e.reward, r.reward);
    ASSERT_EQ(e.terminal, r.terminal);
    ASSERT_EQ(env.state_index(), sim.state_index(s));
    EXPECT_EQ(flat.reward(before, a, sim.state_index(s)), r.reward);
    EXPECT_EQ(flat.terminal(before, a, sim.state_index(s)), r.terminal);
    if (r.terminal) {
      env.reset(rng_env);
      sim.sample_start(s, rng_sim);
    }
  }
  sim.set_state(s, 7);
  EXPECT_EQ(sim.state_index(s), 7);
  // A rollout step moves the state like a step (the goal never changes).
  const int goal = s.values[2];
  const auto rr = sim.rollout_step(s, gridworld::kUp, rng_sim);
  EXPECT_EQ(s.values[2], goal);
  EXPECT_FALSE(rr.terminal && rr.reward == 0.0);
  EXPECT_THROW(sim.set_state(s, 150), InvalidArgument);
}

TEST(CountsFromModel, AveragesMissingAndRepeatsExtraParents) {
  // Output 0 (card 2) with model parent {input 0 (card 2)}; input 1 has card 3.
  bn::TwoSliceStructure st({2, 3}, {2});
  st.set_parents(0, {0});
  bn::Network model(st);
  const std::vector<double> r0{0.8, 0.2}, r1{0.4, 0.6};
  model.table(0).set_row(0, r0);
  model.table(0).set_row(1, r1);
  const auto same = counts_from_model(model, 0, std::vector<int>{0}, 10.0);
  EXPECT_DOUBLE_EQ(same.count(0, 0), 8.0);
  EXPECT_DOUBLE_EQ(same.count(1, 1), 6.0);
  const auto none = counts_from_model(model, 0, {}, 10.0);
  EXPECT_DOUBLE_EQ(none.count(0, 0), 6.0);
  EXPECT_DOUBLE_EQ(none.count(0, 1), 4.0);
  const auto other = counts_from_model(model, 0, std::vector<int>{1}, 10.0);
  ASSERT_EQ(other.num_configs(), 3);
  EXPECT_DOUBLE_EQ(other.count(2, 0), 6.0);
  const auto both = counts_from_model(model, 0, std::vector<int>{0, 1}, 10.0);
  ASSERT_EQ(both.num_configs(), 6);
  EXPECT_DOUBLE_EQ(both.count(1 * 3 + 2, 1), 6.0);  // input 0 = 1, input 1 = 2
  EXPECT_THROW((void)counts_from_model(model, 0, std::vector<int>{0}, 0.0), InvalidArgument);
  EXPECT_THROW((void)counts_from_model(model, 1, {}, 1.0), InvalidArgument);
}

TEST(Validate, CatchesInconsistencies) {
  FactoredDomain d = make_tiger();
  EXPECT_NO_THROW(validate(d));
  FactoredDomain a = d;
  a.action_names.pop_back();
  EXPECT_THROW(validate(a), InvalidArgument);
  FactoredDomain b = d;
  b.true_structure[tiger::kListen] = b.true_structure[tiger::kOpenLeft];
  EXPECT_THROW(validate(b), InvalidArgument);
  FactoredDomain c = d;
  c.structure_prior[tiger::kListen].forbid_edge(1, 1);  // forbid hear <- tiger'
  EXPECT_THROW(validate(c), InvalidArgument);
  FactoredDomain e = d;
  e.reward = nullptr;
  EXPECT_THROW(validate(e), InvalidArgument);
}

}  // namespace
}  // namespace fbrl::domains
