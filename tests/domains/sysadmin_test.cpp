// SysAdmin: the true model against its definition (ring and star), the unknown-topology prior
// (uniform over the admitted parent sets, bounded), and the refusals.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/domains/sysadmin.hpp"

namespace {

using fbrl::domains::FactoredDomain;
using fbrl::domains::make_sysadmin;

// P(m_i' = up) under `action` with previous statuses `s`.
double p_up(const FactoredDomain& d, int action, int i, const std::vector<int>& s) {
  std::vector<int> values(static_cast<std::size_t>(d.num_nodes()), 0);
  std::copy(s.begin(), s.end(), values.begin());
  const auto& net = d.true_model[static_cast<std::size_t>(action)];
  return net.table(i).expected(net.structure().parent_config(i, values), 1);
}

TEST(SysAdmin, RingModelMatchesItsDefinition) {
  const FactoredDomain d = make_sysadmin();
  EXPECT_EQ(d.name, "sysadmin-ring-8");
  EXPECT_EQ(d.num_state_features(), 8);
  EXPECT_EQ(d.state_space.size(), 256);
  EXPECT_EQ(d.num_actions, 9);
  EXPECT_EQ(d.action_names.back(), "nothing");
  const int nothing = 8;
  std::vector<int> all_up(8, 1);
  EXPECT_DOUBLE_EQ(p_up(d, nothing, 3, all_up), 0.95);
  std::vector<int> left_down = all_up;
  left_down[2] = 0;  // machine 3 depends on machine 2 on the ring
  EXPECT_DOUBLE_EQ(p_up(d, nothing, 3, left_down), 0.45);
  EXPECT_DOUBLE_EQ(p_up(d, nothing, 1, left_down), 0.95);  // 2 does not affect 1
  std::vector<int> down = all_up;
  down[3] = 0;
  EXPECT_DOUBLE_EQ(p_up(d, nothing, 3, down), 0.05);
  EXPECT_DOUBLE_EQ(p_up(d, 3, 3, down), 1.0);                  // reboot-3
  EXPECT_EQ(d.true_structure[nothing].parents(0).size(), 2U);  // m7 -> m0 wraps around
  EXPECT_EQ(d.true_structure[nothing].parents(0)[1], 7);
  const std::vector<int> s(8, 1);
  std::vector<int> s2(8, 1);
  s2[0] = 0;
  EXPECT_DOUBLE_EQ(d.reward(s, nothing, s2), 7.0);
  EXPECT_FALSE(d.terminal(s, nothing, s2));
}

TEST(SysAdmin, StarDependsOnTheServer) {
  const FactoredDomain d = make_sysadmin({.machines = 5, .topology = "star"});
  const int nothing = 5;
  std::vector<int> server_down{0, 1, 1, 1, 1};
  EXPECT_DOUBLE_EQ(p_up(d, nothing, 4, server_down), 0.45);
  EXPECT_EQ(d.true_structure[nothing].parents(0).size(), 1U);  // the server: itself only
}

TEST(SysAdmin, PriorIsUniformOverBoundedParentSets) {
  const FactoredDomain d = make_sysadmin();
  const int nothing = 8;
  const auto& sp = d.structure_prior[nothing];
  EXPECT_EQ(sp.max_in_degree(), 4);
  EXPECT_EQ(sp.candidates().size(), 8U * 7U);  // every other machine, for every machine
  EXPECT_TRUE(d.learned[nothing][0]);
  EXPECT_FALSE(d.learned[nothing][8]);  // the signals are known
  EXPECT_FALSE(d.learned[0][0]);        // reboot-0 makes m0 up: known
  // Uniform: the truth (one other parent per machine) and the required graph (none) have the
  // same prior probability; a machine with 4 other parents has none.
  EXPECT_DOUBLE_EQ(sp.log_prior(d.true_structure[nothing]),
                   sp.log_prior(d.prior_structure[nothing]));
  auto crowded = d.prior_structure[nothing];
  crowded.set_parents(0, {0, 1, 2, 3, 4});
  EXPECT_TRUE(std::isinf(sp.log_prior(crowded)));
  // The prior mean keeps the status with probability 0.8 whatever the other parents.
  EXPECT_DOUBLE_EQ(d.prior_model[nothing].table(3).expected(0, 0), 0.8);
}

TEST(SysAdmin, RefusesWhatItCannotHold) {
  // 50 machines are a model (the factored state samplers serve it; the flat one refuses).
  const FactoredDomain big = make_sysadmin({.machines = 50});
  EXPECT_EQ(big.state_space.num_variables(), 50);
  EXPECT_THROW((void)make_sysadmin({.machines = 63}), fbrl::InvalidArgument);
  try {
    (void)make_sysadmin({.machines = 64});
    ADD_FAILURE() << "64 machines accepted";
  } catch (const fbrl::InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("64 machines is outside [2, 62]"), std::string::npos);
  }
  EXPECT_THROW((void)make_sysadmin({.topology = "mesh"}), fbrl::InvalidArgument);
  EXPECT_THROW((void)make_sysadmin({.machines = 1}), fbrl::InvalidArgument);
}

}  // namespace
