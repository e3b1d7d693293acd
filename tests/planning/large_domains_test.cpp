// The agents on the larger factored domains: every agent runs on a small RockSample, the tabular
// BA-POMCP refuses RockSample(7, 8) before allocating anything, and the structure draws of the
// bounded SysAdmin prior are exact per node (no whole-graph rejection), also when a prior spec
// gives each learned node its own bound.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/domains/prior_spec.hpp"
#include "fbrl/domains/rocksample.hpp"
#include "fbrl/domains/simulator.hpp"
#include "fbrl/domains/sysadmin.hpp"
#include "fbrl/domains/tabular.hpp"
#include "fbrl/inference/bayes_adaptive.hpp"
#include "fbrl/planning/agents.hpp"
#include "fbrl/planning/fba_pomcp.hpp"
#include "fbrl/planning/tabular_counts.hpp"
#include "fbrl_test.hpp"

namespace {

namespace bn = fbrl::bn;
namespace domains = fbrl::domains;
using fbrl::planning::AgentOptions;

auto tabular_prior = [](const domains::FactoredDomain& d) {
  return domains::make_tabular_prior(d);
};

TEST(LargeDomains, EveryAgentRunsOnASmallRockSample) {
  const domains::FactoredDomain d = domains::make_rocksample({.size = 4, .rocks = 2});
  bn::Rng rng(::fbrl::testing::seed(1401));
  for (std::string_view name : fbrl::planning::agent_names()) {
    SCOPED_TRACE(std::string(name));
    AgentOptions o;
    o.particles = 16;
    o.planner = {.exploration = d.reward_range, .max_depth = 6, .simulations = 32};
    o.horizon = 6;
    o.reinvigoration.chains = 2;
    o.reinvigoration.burn_in = 2;
    auto agent = fbrl::planning::make_agent_by_name(name, d, o, tabular_prior);
    domains::DomainEnvironment env(d);
    for (int e = 0; e < 2; ++e) {
      env.reset(rng);
      for (int t = 0; t < 6; ++t) {
        const int a = agent->act(rng);
        ASSERT_GE(a, 0);
        ASSERT_LT(a, d.num_actions);
        const domains::ObservedStep s = env.step(a, rng);
        EXPECT_TRUE(std::isfinite(s.reward));
        agent->observe(a, s.observation, s.reward, s.terminal, rng);
        if (s.terminal) break;
      }
      agent->end_episode(rng);
    }
  }
}

TEST(LargeDomains, TabularCountsOfRockSample78AreRefusedBeforeAllocating) {
  const domains::FactoredDomain d = domains::make_rocksample();
  const std::int64_t S = d.state_space.size();
  // 50,176 flat states x 13 actions: |S|^2 |A| counts of 8 bytes, about 244 GiB per copy.
  const double bytes = fbrl::planning::tabular_counts_bytes(S, d.num_actions, 3);
  EXPECT_GT(bytes, 8.0 * static_cast<double>(S) * static_cast<double>(S) * d.num_actions);
  EXPECT_LT(bytes, 8.5 * static_cast<double>(S) * static_cast<double>(S) * d.num_actions);
  bool prior_built = false;
  auto never = [&](const domains::FactoredDomain& dd) {
    prior_built = true;
    return domains::make_tabular_prior(dd);
  };
  try {
    (void)fbrl::planning::make_agent_by_name("ba-pomcp", d, AgentOptions{}, never);
    ADD_FAILURE() << "ba-pomcp accepted RockSample(7, 8)";
  } catch (const fbrl::planning::TabularTooLarge& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("50176 states, 13 actions and 3 observations"), std::string::npos) << what;
    EXPECT_NE(what.find("GiB"), std::string::npos) << what;
  }
  EXPECT_FALSE(prior_built);
  // TabularCounts itself refuses, too (the .pomdp path), before its rows are allocated.
  EXPECT_THROW(fbrl::planning::TabularCounts(50'000, 13, 3), fbrl::planning::TabularTooLarge);
  // SysAdmin n = 8 fits (4.7 MB).
  EXPECT_NO_THROW(fbrl::planning::check_tabular_counts_fit(256, 9, 256));
}

// The exact restricted prior of one node: candidate parents with probabilities q, at most
// `budget` of them: P(set) proportional to prod q_i^[i in set] (1 - q_i)^[i not in set].
std::map<std::vector<int>, double> restricted_prior(const std::vector<int>& parents,
                                                    const std::vector<double>& q, int budget) {
  std::map<std::vector<int>, double> out;
  double total = 0.0;
  const int m = static_cast<int>(parents.size());
  for (int mask = 0; mask < (1 << m); ++mask) {
    if (std::popcount(static_cast<unsigned>(mask)) > budget) continue;
    double w = 1.0;
    std::vector<int> set;
    for (int i = 0; i < m; ++i) {
      const bool in = (mask >> i) & 1;
      w *= in ? q[i] : 1.0 - q[i];
      if (in) set.push_back(parents[i]);
    }
    out[set] = w;
    total += w;
  }
  for (auto& [set, w] : out) w /= total;
  return out;
}

TEST(LargeDomains, BoundedStructureDrawsAreExactPerNode) {
  // SysAdmin with 4 machines, at most own status + 1 other: machine 0's other parent is one of
  // {1, 2, 3} or none. Unequal candidate probabilities make the restriction visible.
  domains::FactoredDomain d = domains::make_sysadmin({.machines = 4, .max_parents = 2});
  const int nothing = 4;
  const std::vector<int> others{1, 2, 3};
  const std::vector<double> q{0.2, 0.5, 0.9};
  for (std::size_t i = 0; i < others.size(); ++i)
    d.structure_prior[nothing].set_edge_probability(others[i], 0, q[i]);
  const auto model = std::make_shared<const fbrl::inference::BayesAdaptiveModel>(
      fbrl::planning::bayes_adaptive_spec(d, fbrl::planning::StructureKnowledge::structure_prior));
  const auto exact = restricted_prior(others, q, 1);
  std::map<std::vector<int>, int> seen;
  bn::Rng rng(::fbrl::testing::seed(1402));
  const int draws = 20000;
  for (int i = 0; i < draws; ++i) {
    const bn::TwoSliceStructure g = model->sample_structure(nothing, rng);
    std::vector<int> set;
    for (int p : g.parents(0)) {
      if (p != 0) set.push_back(p);
    }
    EXPECT_TRUE(g.has_edge(0, 0));  // its own status, required
    ++seen[set];
  }
  EXPECT_EQ(seen.size(), exact.size());  // never two other parents
  for (const auto& [set, p] : exact) {
    // 5 binomial standard deviations.
    EXPECT_NEAR(seen[set] / static_cast<double>(draws), p, 5.0 * std::sqrt(p * (1 - p) / draws))
        << (set.empty() ? -1 : set[0]);
  }
}

TEST(LargeDomains, PriorSpecBoundsEachLearnedNodeOnItsOwn) {
  // SysAdmin with 4 machines and at most 2 parents per node; the spec raises machine 1's bound
  // under `nothing` to 3 (its own status + 2 others) and leaves machine 0's at 2.
  domains::FactoredDomain d = domains::make_sysadmin({.machines = 4, .max_parents = 2});
  const int nothing = 4;
  domains::PriorSpec spec = domains::prior_spec_of(d);
  for (auto& s : spec.nodes) {
    if (s.action == nothing && s.output == 1) s.max_parents = 3;
  }
  domains::apply_prior_spec(d, spec);
  EXPECT_EQ(d.structure_prior[nothing].max_in_degree(0), 2);
  EXPECT_EQ(d.structure_prior[nothing].max_in_degree(1), 3);
  for (const auto& s : domains::prior_spec_of(d).nodes) {
    EXPECT_EQ(s.max_parents, s.action == nothing && s.output == 1 ? 3 : 2);  // written back
  }
  const auto model = std::make_shared<const fbrl::inference::BayesAdaptiveModel>(
      fbrl::planning::bayes_adaptive_spec(d, fbrl::planning::StructureKnowledge::structure_prior));
  bn::Rng rng(::fbrl::testing::seed(1403));
  int two_others = 0;
  for (int i = 0; i < 2000; ++i) {
    const bn::TwoSliceStructure g = model->sample_structure(nothing, rng);
    ASSERT_LE(g.parents(0).size(), 2U);
    ASSERT_LE(g.parents(1).size(), 3U);
    two_others += g.parents(1).size() == 3U ? 1 : 0;
  }
  // Uniform over the 1 + 3 + 3 parent sets of machine 1: P(two others) = 3/7, so 2000 draws
  // give about 857; a count of 0 would mean the old whole-network bound.
  EXPECT_GT(two_others, 600);
  // A bound below the required parents (its own status) is refused, naming the node.
  for (auto& s : spec.nodes) {
    if (s.action == nothing && s.output == 1) s.max_parents = 0;
  }
  try {
    domains::apply_prior_spec(d, spec);
    FAIL() << "a bound below the required parents was accepted";
  } catch (const fbrl::InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("below the 1 required parents"), std::string::npos)
        << e.what();
  }
}

TEST(LargeDomains, TenMachinesDrawWithoutRejection) {
  // Whole-graph rejection would accept a draw of `nothing` with probability
  // (130 / 512)^10 ~ 1e-6 here; per node there is nothing to reject. A machine's number k of
  // other parents has P(k) = C(9, k) / 130 for k <= 3 (uniform over the admitted sets).
  const domains::FactoredDomain d = domains::make_sysadmin({.machines = 10});
  const auto model = std::make_shared<const fbrl::inference::BayesAdaptiveModel>(
      fbrl::planning::bayes_adaptive_spec(d, fbrl::planning::StructureKnowledge::structure_prior));
  bn::Rng rng(::fbrl::testing::seed(1403));
  const int nothing = 10;
  std::vector<int> sizes(4, 0);
  const int draws = 500;
  for (int i = 0; i < draws; ++i) {
    const bn::TwoSliceStructure g = model->sample_structure(nothing, rng);
    for (int j = 0; j < 10; ++j) {
      const auto k = g.parents(j).size() - 1;
      ASSERT_LE(k, 3U);
      ++sizes[k];
    }
  }
  const double exact[4] = {1.0 / 130, 9.0 / 130, 36.0 / 130, 84.0 / 130};
  const double n = 10.0 * draws;
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(sizes[k] / n, exact[k], 5.0 * std::sqrt(exact[k] * (1 - exact[k]) / n)) << k;
  }
}

}  // namespace
