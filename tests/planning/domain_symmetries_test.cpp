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

TEST(DomainSymmetries, FactoredTiger) {
  const auto d = domains::make_factored_tiger();
  const auto sym = found(d);
  for (const auto& s : sym) std::printf("factored-tiger: %s\n", s.c_str());
  EXPECT_FALSE(sym.empty());
}

TEST(DomainSymmetries, OtherDomains) {
  for (const auto& [name, d] :
       {std::pair{std::string("collision-avoidance"), domains::make_collision_avoidance()},
        std::pair{std::string("gridworld"), domains::make_gridworld()},
        std::pair{std::string("sysadmin"), domains::make_sysadmin()}}) {
    const auto sym = found(d);
    std::printf("%s: %zu\n", name.c_str(), sym.size());
    for (const auto& s : sym) std::printf("  %s\n", s.c_str());
  }
}

}  // namespace
}  // namespace fbrl::planning
