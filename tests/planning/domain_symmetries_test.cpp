// What the symmetry finder (fbrl/inference/symmetry.hpp) finds on the built-in domains, in the
// agents' settings (structure prior of the domain; knows-structure; rewards as evidence).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "fbrl/domains/collision_avoidance.hpp"
#include "fbrl/domains/gridworld.hpp"
#include "fbrl/domains/sysadmin.hpp"
#include "fbrl/domains/tiger.hpp"
#include "fbrl/inference/bayes_adaptive.hpp"
#include "fbrl/inference/symmetry.hpp"
#include "fbrl/planning/fba_pomcp.hpp"

namespace fbrl::planning {
namespace {

std::vector<std::string> found(const domains::FactoredDomain& d,
                               StructureKnowledge knowledge = StructureKnowledge::structure_prior,
                               bool evidence = false) {
  const inference::BayesAdaptiveModel model(bayes_adaptive_spec(d, knowledge, evidence));
  inference::SymmetryFinderOptions options;
  // Probes at every reward and terminal flag the domain can give (its reward function's
  // values on a few transitions would do as well; these are the Tiger ones).
  for (double r : {-1.0, 10.0, -100.0}) {
    for (bool t : {false, true}) options.evidence_probes.push_back({r, t});
  }
  std::vector<std::string> out;
  for (const auto& s : inference::find_symmetries(model, options)) {
    out.push_back(s.describe(d.state_space));
  }
  return out;
}

int count_with(const std::vector<std::string>& names, const std::string& part) {
  int k = 0;
  for (const auto& n : names) k += n.find(part) != std::string::npos ? 1 : 0;
  return k;
}

// The tiger and the 7 uninformative features are hidden, uniform at the start, unchanged by
// listening and redrawn uniformly by opening; the structure prior gives hear the same 0.5 edge
// from each. So every flip (8) and every swap (28) is a symmetry. The prior counts are not
// invariant (they favour the tiger), which the acceptance ratio takes care of.
TEST(DomainSymmetries, FactoredTigerHasEveryFlipAndSwap) {
  const auto d = domains::make_factored_tiger();
  const auto sym = found(d);
  EXPECT_EQ(sym.size(), 36u);
  EXPECT_EQ(count_with(sym, "relabel"), 8);
  EXPECT_EQ(count_with(sym, "swap tiger<->"), 7);
  EXPECT_EQ(sym.front(), "relabel tiger left<->right");
}

// Knows-structure requires hear <- tiger' and forbids the other edges: the swaps with the tiger
// go, the tiger's flip stays (the mirror image is still a relabelling the prior counts decide).
TEST(DomainSymmetries, FactoredTigerKnowsStructureKeepsTheTigerFlipOnly) {
  const auto sym = found(domains::make_factored_tiger(), StructureKnowledge::true_structure);
  EXPECT_EQ(sym.size(), 8u + 21u);
  EXPECT_EQ(count_with(sym, "tiger"), 1);
}

// With rewards as evidence the reward reads the tiger: nothing that moves it is proposed.
TEST(DomainSymmetries, FactoredTigerWithRewardEvidenceLeavesTheTigerAlone) {
  const auto sym = found(domains::make_factored_tiger(), StructureKnowledge::structure_prior, true);
  EXPECT_EQ(sym.size(), 7u + 21u);
  EXPECT_EQ(count_with(sym, "tiger"), 0);
}

TEST(DomainSymmetries, CollisionAvoidanceGridworldAndSysAdminHaveNone) {
  EXPECT_TRUE(found(domains::make_collision_avoidance()).empty());
  EXPECT_TRUE(found(domains::make_gridworld()).empty());
  EXPECT_TRUE(found(domains::make_sysadmin()).empty());
}

}  // namespace
}  // namespace fbrl::planning
