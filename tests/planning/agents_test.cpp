// The planning agents (agents.hpp): every agent type runs episodes of every reference domain,
// the Bayes-adaptive beliefs learn Tiger's listening accuracy, episodes reset only the state,
// impossible observations are counted and survived, and reinvigoration is triggered.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "fbrl/domains/collision_avoidance.hpp"
#include "fbrl/domains/flat_pomdp.hpp"
#include "fbrl/domains/gridworld.hpp"
#include "fbrl/domains/simulator.hpp"
#include "fbrl/domains/tabular.hpp"
#include "fbrl/domains/tiger.hpp"
#include "fbrl/planning/agent.hpp"
#include "fbrl/planning/agents.hpp"
#include "fbrl_test.hpp"

namespace fbrl::planning {
namespace {

static_assert(std::derived_from<FactoredBayesAgent, Agent>);
static_assert(std::derived_from<KnownModelAgent, Agent>);
static_assert(std::derived_from<TabularBayesAgent<FactoredFlatRewardTerminal>, Agent>);
static_assert(std::derived_from<FlatKnownModelAgent<domains::FlatPomdp>, Agent>);
static_assert(GenerativeModel<FlatModel<domains::FlatPomdp>>);

/// A factored domain's true world behind the run-time Environment seam.
class DomainEnv final : public Environment {
 public:
  explicit DomainEnv(const domains::FactoredDomain& d) : env_(d) {}
  void reset(bn::Rng& rng) override { env_.reset(rng); }
  EnvironmentStep step(int action, bn::Rng& rng) override {
    const auto r = env_.step(action, rng);
    return {r.observation, r.reward, r.terminal};
  }
  [[nodiscard]] int num_actions() const override { return env_.num_actions(); }
  [[nodiscard]] double discount() const override { return env_.discount(); }
  [[nodiscard]] const domains::DomainEnvironment& inner() const { return env_; }

 private:
  domains::DomainEnvironment env_;
};

/// A flat POMDP's world.
class FlatEnv final : public Environment {
 public:
  explicit FlatEnv(const domains::FlatPomdp& m) : m_(&m) {}
  void reset(bn::Rng& rng) override { s_ = m_->sample_start(rng); }
  EnvironmentStep step(int action, bn::Rng& rng) override {
    const auto r = m_->step(s_, action, rng);
    return {r.observation, r.reward, r.terminal};
  }
  [[nodiscard]] int num_actions() const override { return m_->num_actions(); }
  [[nodiscard]] double discount() const override { return m_->discount(); }

 private:
  const domains::FlatPomdp* m_;
  int s_ = 0;
};

/// Plays `episodes` episodes of at most `horizon` steps (the experiment runner's loop); returns
/// the mean discounted return.
double play(Agent& agent, Environment& env, int episodes, int horizon, bn::Rng& rng) {
  double total = 0.0;
  for (int e = 0; e < episodes; ++e) {
    env.reset(rng);
    double weight = 1.0;
    for (int t = 0; t < horizon; ++t) {
      const int a = agent.act(rng);
      EXPECT_GE(a, 0);
      EXPECT_LT(a, env.num_actions());
      const EnvironmentStep s = env.step(a, rng);
      total += weight * s.reward;
      weight *= env.discount();
      agent.observe(a, s.observation, s.reward, s.terminal, rng);
      if (s.terminal) break;
    }
    agent.end_episode(rng);
  }
  return total / episodes;
}

struct DomainCase {
  std::string name;
  domains::FactoredDomain domain;
  int horizon;
};

std::vector<DomainCase> domain_cases() {
  std::vector<DomainCase> cases;
  cases.push_back({"tiger", domains::make_tiger({.k = 0}), 8});
  cases.push_back({"factored tiger k=2", domains::make_factored_tiger({.k = 2}), 8});
  cases.push_back(
      {"collision avoidance 4x3", domains::make_collision_avoidance({.width = 4, .height = 3}), 3});
  cases.push_back({"gridworld N=3", domains::make_gridworld({.size = 3}), 8});
  return cases;
}

AgentOptions small_options(const domains::FactoredDomain& d, int horizon) {
  AgentOptions o;
  o.particles = 24;
  o.planner = {.exploration = d.reward_range, .max_depth = horizon, .simulations = 48};
  o.horizon = horizon;
  o.reinvigoration.chains = 2;
  o.reinvigoration.burn_in = 3;
  return o;
}

auto tabular_prior = [](const domains::FactoredDomain& d) {
  return domains::make_tabular_prior(d);
};

TEST(Agents, EveryAgentRunsEpisodesOfEveryDomain) {
  bn::Rng rng(::fbrl::testing::seed(901));
  for (const DomainCase& c : domain_cases()) {
    for (std::string_view name : agent_names()) {
      SCOPED_TRACE(c.name + " / " + std::string(name));
      const AgentOptions o = small_options(c.domain, c.horizon);
      std::unique_ptr<Agent> agent = make_agent_by_name(name, c.domain, o, tabular_prior);
      DomainEnv env(c.domain);
      const double ret = play(*agent, env, 3, c.horizon, rng);
      EXPECT_TRUE(std::isfinite(ret));
      const AgentStats s = agent->stats();
      EXPECT_GE(s.reinvigorations, 0);
      EXPECT_GE(s.belief_failures, 0);
      if (name != "fba-pomcp" && name != "knows-structure") {  // the two that reinvigorate
        EXPECT_EQ(s.reinvigorations, 0);
      }
    }
  }
  EXPECT_THROW(
      (void)make_agent_by_name("nope", domains::make_tiger(), AgentOptions{}, tabular_prior),
      InvalidArgument);
}

// A low threshold makes the fba-pomcp agent reinvigorate in every domain (each observation
// costs at least ~0.2 nats of log-likelihood under the prior belief).
TEST(Agents, FbaPomcpReinvigoratesInEveryDomain) {
  bn::Rng rng(::fbrl::testing::seed(911));
  for (const DomainCase& c : domain_cases()) {
    SCOPED_TRACE(c.name);
    AgentOptions o = small_options(c.domain, c.horizon);
    o.threshold = -1.0;
    auto agent = make_fba_pomcp_agent(c.domain, o);
    DomainEnv env(c.domain);
    EXPECT_TRUE(std::isfinite(play(*agent, env, 4, c.horizon, rng)));
    EXPECT_GE(agent->stats().reinvigorations, 1);
    EXPECT_EQ(agent->stats().belief_failures, 0);
    EXPECT_EQ(agent->belief().filter().size(), o.particles);
  }
}

TEST(Agents, CountsModesAndTreeReuseRun) {
  bn::Rng rng(::fbrl::testing::seed(902));
  const auto d = domains::make_factored_tiger({.k = 2});
  for (FbaCounts mode : {FbaCounts::incremental, FbaCounts::frozen, FbaCounts::root_sample}) {
    SCOPED_TRACE(to_string(mode));
    AgentOptions o = small_options(d, 8);
    o.counts = mode;
    o.planner.reuse_tree = true;
    auto agent = make_fba_pomcp_agent(d, o);
    DomainEnv env(d);
    EXPECT_TRUE(std::isfinite(play(*agent, env, 2, 8, rng)));
    if (mode != FbaCounts::root_sample) {
      auto ba = make_ba_pomcp_agent(d, domains::make_tabular_prior(d), o);
      EXPECT_TRUE(std::isfinite(play(*ba, env, 2, 8, rng)));
    } else {
      EXPECT_THROW((void)make_ba_pomcp_agent(d, domains::make_tabular_prior(d), o),
                   InvalidArgument);
    }
  }
}

TEST(Agents, FlatKnownModelAgentPlaysTheFlatTiger) {
  bn::Rng rng(::fbrl::testing::seed(903));
  const auto flat = std::make_shared<const domains::FlatPomdp>(domains::flat_tiger());
  AgentOptions o;
  o.particles = 200;
  o.planner = {.exploration = 110.0, .max_depth = 6, .simulations = 2000};
  auto agent = make_flat_known_model_agent(flat, o);
  EXPECT_EQ(agent->act(rng), domains::tiger::kListen);  // b = 0.5: listening is optimal
  FlatEnv env(*flat);
  EXPECT_TRUE(std::isfinite(play(*agent, env, 3, 10, rng)));
  EXPECT_THROW(agent->observe(0, 7, 0.0, false, rng), InvalidArgument);
}

TEST(Agents, KnownModelAgentListensFirstAndOpensAfterEvidence) {
  bn::Rng rng(::fbrl::testing::seed(904));
  const auto d = domains::make_tiger({.k = 0});
  AgentOptions o;
  o.particles = 500;
  o.planner = {.exploration = 110.0, .max_depth = 6, .simulations = 3000};
  auto agent = make_known_model_agent(d, o);
  EXPECT_EQ(agent->act(rng), domains::tiger::kListen);
  // Three "hear left" in a row: P(tiger right) = 0.0055, opening the right door is optimal.
  for (int i = 0; i < 3; ++i) agent->observe(domains::tiger::kListen, 0, -1.0, false, rng);
  EXPECT_EQ(agent->act(rng), domains::tiger::kOpenRight);
}

/// sum_i w_i x (mean over the parent configurations of P(hear = tiger' | config)) for the
/// listen network: 0.5 for a graph without the tiger' -> hear edge.
double expected_listen_accuracy(const inference::BayesAdaptiveBelief& b) {
  const int n = b.model().num_state_features();
  const int hear = n;        // output index of the observation feature
  const int tiger_next = n;  // node id of tiger'
  double total = 0.0;
  const auto particles = b.filter().particles();
  for (std::size_t i = 0; i < particles.size(); ++i) {
    const auto& st = particles[i].graph(domains::tiger::kListen);
    const bn::CountTable t = b.model().table(particles[i], domains::tiger::kListen, hear);
    const auto parents = st.parents(hear);
    const auto strides = st.parent_strides(hear);
    double acc = 0.0;
    for (int c = 0; c < t.num_configs(); ++c) {
      int tiger = -1;
      for (std::size_t k = 0; k < parents.size(); ++k) {
        if (parents[k] == tiger_next) tiger = (c / strides[k]) % 2;
      }
      acc += tiger < 0 ? 0.5 * (t.expected(c, 0) + t.expected(c, 1)) : t.expected(c, tiger);
    }
    total += b.filter().weight(i) * acc / t.num_configs();
  }
  return total;
}

/// Feeds `episodes` episodes of `listens` real listens (observations from the true Tiger).
void listen_episodes(Agent& agent, const domains::FactoredDomain& d, int episodes, int listens,
                     bn::Rng& rng) {
  domains::DomainEnvironment env(d);
  for (int e = 0; e < episodes; ++e) {
    env.reset(rng);
    for (int t = 0; t < listens; ++t) {
      const auto r = env.step(domains::tiger::kListen, rng);
      agent.observe(domains::tiger::kListen, r.observation, r.reward, r.terminal, rng);
    }
    agent.end_episode(rng);
  }
}

// 25 episodes of 12 listens (300 observations, accuracy 0.85). The posterior mean of the
// accuracy given the true side is known would be (6 + 255) / (10 + 300) = 0.84 with a posterior
// sd of 0.02; the side is inferred from the same listens, which costs a little. Bound: within
// 0.06 (3 sd) of 0.85, and far from the prior's 0.6.
TEST(Agents, KnowsStructureBeliefLearnsTheListeningAccuracy) {
  bn::Rng rng(::fbrl::testing::seed(905));
  const auto d = domains::make_tiger({.k = 0});
  AgentOptions o;
  o.particles = 200;
  auto agent = make_knows_structure_agent(d, o);
  agent->initialize(rng);
  EXPECT_NEAR(expected_listen_accuracy(agent->belief()), 0.6, 1e-12);
  listen_episodes(*agent, d, 25, 12, rng);
  EXPECT_NEAR(expected_listen_accuracy(agent->belief()), 0.85, 0.06);
  EXPECT_EQ(agent->stats().belief_failures, 0);
}

// Classic Tiger (k = 0): the structure prior has one candidate edge, tiger' -> hear, present in
// half of the prior particles (accuracy 0.6 with it, 0.5 without: 0.55 overall). 300 listens in
// episodes of 12 favour the edge by roughly e^60 (each episode's hears agree with one hidden
// side), so the belief's accuracy moves to ~0.84 (0.78..0.88 over 30 seeds); bound 0.75.
// (With k >= 1 listens alone cannot tell tiger' -> hear from f_i' -> hear: every f_i is a hidden
// per-episode coin like the tiger; only the prior's 0.6-vs-0.5 asymmetry, about 10:1 per
// alternative feature, prefers the tiger. So the test uses k = 0.)
TEST(Agents, FbaPomcpBeliefLearnsTheListeningAccuracyAndReinvigorates) {
  bn::Rng rng(::fbrl::testing::seed(906));
  const auto d = domains::make_tiger({.k = 0});
  AgentOptions o;
  o.particles = 100;
  o.reinvigoration.chains = 4;
  o.reinvigoration.burn_in = 10;
  auto agent = make_fba_pomcp_agent(d, o);
  agent->initialize(rng);
  const double prior = expected_listen_accuracy(agent->belief());
  EXPECT_GT(prior, 0.5);
  EXPECT_LT(prior, 0.6);
  listen_episodes(*agent, d, 25, 12, rng);
  EXPECT_GT(expected_listen_accuracy(agent->belief()), 0.75);
  EXPECT_GE(agent->stats().reinvigorations, 1);

  auto no_reinvigoration = make_no_reinvigoration_agent(d, o);
  listen_episodes(*no_reinvigoration, d, 5, 12, rng);
  EXPECT_EQ(no_reinvigoration->stats().reinvigorations, 0);
}

// BA-POMCP's flat observation counts for (listen, s') learn the same accuracy: prior 0.6 on
// every flat state, 300 listens. Bound as above.
TEST(Agents, BaPomcpBeliefLearnsTheListeningAccuracy) {
  bn::Rng rng(::fbrl::testing::seed(907));
  const auto d = domains::make_tiger({.k = 0});
  AgentOptions o;
  o.particles = 200;
  auto agent = make_ba_pomcp_agent(d, domains::make_tabular_prior(d), o);
  auto accuracy = [&] {
    double total = 0.0;
    const auto& f = agent->belief();
    for (std::size_t i = 0; i < f.size(); ++i) {
      const TabularCounts& c = f.particle(i).counts;
      double acc = 0.0;
      for (int s = 0; s < 2; ++s) acc += c.observation_probability(domains::tiger::kListen, s, s);
      total += f.weight(i) * acc / 2.0;
    }
    return total;
  };
  agent->initialize(rng);
  EXPECT_NEAR(accuracy(), 0.6, 1e-12);
  listen_episodes(*agent, d, 25, 12, rng);
  EXPECT_NEAR(accuracy(), 0.85, 0.06);
}

// knows-structure reinvigorates (counts and sequences) and its graphs stay the true ones;
// knows-structure-is never reinvigorates. A threshold of -1 triggers often: each listen's
// likelihood is at most 0.85 here, so the log-likelihood falls below -1 within a few listens.
TEST(Agents, KnowsStructureReinvigoratesWithTheTrueGraphAndRecordsWhenAsked) {
  bn::Rng rng(::fbrl::testing::seed(912));
  const auto d = domains::make_factored_tiger({.k = 2});
  AgentOptions o;
  o.particles = 20;
  o.threshold = -1.0;
  o.record_reinvigorations = true;
  auto agent = make_knows_structure_agent(d, o);
  listen_episodes(*agent, d, 3, 6, rng);
  EXPECT_GT(agent->stats().reinvigorations, 0);
  for (const auto& p : agent->belief().filter().particles()) {
    for (int a = 0; a < d.num_actions; ++a) EXPECT_EQ(p.graph(a), d.true_structure[a]);
  }
  std::vector<ReinvigorationRecord> records;
  agent->take_reinvigorations(records);
  ASSERT_FALSE(records.empty());
  std::int64_t ok = 0;
  for (const auto& r : records) {
    EXPECT_GE(r.step, 1);
    EXPECT_LE(r.step, 6);
    EXPECT_TRUE(r.result.particles.empty());
    EXPECT_TRUE(r.result.diagnostics.nodes.empty());  // the true structure: no node can move
    ok += r.result.status != inference::ReinvigorationStatus::impossible ? 1 : 0;
  }
  EXPECT_EQ(ok, agent->stats().reinvigorations);
  records.clear();
  agent->take_reinvigorations(records);  // taken: none left
  EXPECT_TRUE(records.empty());

  auto is_only = make_agent_by_name("knows-structure-is", d, o, tabular_prior);
  listen_episodes(*is_only, d, 3, 6, rng);
  EXPECT_EQ(is_only->stats().reinvigorations, 0);
  // Without record_reinvigorations nothing accumulates.
  o.record_reinvigorations = false;
  auto quiet = make_knows_structure_agent(d, o);
  listen_episodes(*quiet, d, 3, 6, rng);
  EXPECT_GT(quiet->stats().reinvigorations, 0);
  quiet->take_reinvigorations(records);
  EXPECT_TRUE(records.empty());
}

TEST(Agents, EndEpisodeResetsTheStateAndKeepsTheModel) {
  bn::Rng rng(::fbrl::testing::seed(908));
  const auto d = domains::make_factored_tiger({.k = 2});
  AgentOptions o;
  o.particles = 50;
  auto agent = make_knows_structure_agent(d, o);
  listen_episodes(*agent, d, 1, 10, rng);  // learns something, then end_episode
  auto counts = [&] {
    std::vector<std::uint64_t> out;
    for (const auto& p : agent->belief().filter().particles()) {
      for (double x : p.counts(domains::tiger::kListen)) {
        out.push_back(std::bit_cast<std::uint64_t>(x));
      }
    }
    return out;
  };
  const auto before = counts();
  const std::vector<double> weights(agent->belief().filter().weights().begin(),
                                    agent->belief().filter().weights().end());
  int right = 0;
  const int episodes = 40;
  for (int e = 0; e < episodes; ++e) {
    agent->end_episode(rng);
    for (const auto& p : agent->belief().filter().particles()) right += p.state()[0];
  }
  EXPECT_EQ(counts(), before);
  EXPECT_EQ(std::vector<double>(agent->belief().filter().weights().begin(),
                                agent->belief().filter().weights().end()),
            weights);
  // States are fresh start draws: tiger right with p 1/2 (2000 draws, 5 sigma = 0.056).
  EXPECT_NEAR(static_cast<double>(right) / static_cast<double>(episodes * o.particles), 0.5, 0.056);
}

// Gridworld's goal is observed exactly. After one observation of goal 0 every particle has
// goal 0; an observation of goal 1 is then impossible under every particle.
TEST(Agents, ImpossibleObservationsAreCountedAndSurvived) {
  bn::Rng rng(::fbrl::testing::seed(909));
  const auto d = domains::make_gridworld({.size = 3});
  auto obs = [&](int goal) { return d.observation_space.encode(std::vector<int>{0, 0, goal}); };
  for (std::string_view name : agent_names()) {
    SCOPED_TRACE(std::string(name));
    AgentOptions o = small_options(d, 6);
    auto agent = make_agent_by_name(name, d, o, tabular_prior);
    agent->observe(domains::gridworld::kLeft, obs(0), 0.0, false, rng);
    EXPECT_EQ(agent->stats().belief_failures, 0);
    agent->observe(domains::gridworld::kLeft, obs(1), 0.0, false, rng);
    EXPECT_EQ(agent->stats().belief_failures, 1);
    // The history is impossible under every model (the goal never changes within an episode),
    // so reinvigoration finds nothing and the belief carries on.
    EXPECT_EQ(agent->stats().reinvigorations, 0);
    const int a = agent->act(rng);
    EXPECT_GE(a, 0);
    EXPECT_LT(a, d.num_actions);
    agent->end_episode(rng);
    agent->observe(domains::gridworld::kLeft, obs(1), 0.0, false, rng);
    EXPECT_EQ(agent->stats().belief_failures, 1);  // a new episode: goal 1 is possible again
  }
}

TEST(Agents, RejectsBadInput) {
  bn::Rng rng(::fbrl::testing::seed(910));
  const auto d = domains::make_tiger({.k = 0});
  AgentOptions o;
  o.particles = 0;
  EXPECT_THROW((void)make_fba_pomcp_agent(d, o), InvalidArgument);
  o.particles = 10;
  o.horizon = -1;
  EXPECT_THROW((void)make_known_model_agent(d, o), InvalidArgument);
  o.horizon = 0;
  auto agent = make_knows_structure_agent(d, o);
  EXPECT_THROW(agent->observe(3, 0, 0.0, false, rng), InvalidArgument);
  EXPECT_THROW(agent->observe(2, 2, 0.0, false, rng), InvalidArgument);
  auto known = make_known_model_agent(d, o);
  EXPECT_THROW(known->observe(2, -1, 0.0, false, rng), InvalidArgument);
}

TEST(Agents, SearchDepthFollowsTheRemainingHorizon) {
  AgentOptions o;
  o.planner.max_depth = 20;
  o.horizon = 0;
  EXPECT_EQ(detail::search_depth(o, 5), 20);
  o.horizon = 8;
  EXPECT_EQ(detail::search_depth(o, 0), 8);
  EXPECT_EQ(detail::search_depth(o, 5), 3);
  EXPECT_EQ(detail::search_depth(o, 9), 1);
}

}  // namespace
}  // namespace fbrl::planning
