// A PomdpX file written outside fbrl's writer: Tiger transcribed by hand in the APPL toolkit's
// conventions (domains/data/tiger_appl.pomdpx). It parses, and it is the same model as the
// Cassandra version of the same problem (domains/data/tiger.95.pomdp), entry by entry.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "fbrl/domains/flat_pomdp.hpp"
#include "fbrl/domains/pomdp_reader.hpp"
#include "fbrl/domains/pomdpx.hpp"
#include "fbrl/domains/tabular.hpp"

namespace {

std::string data(const std::string& name) {
  return std::string(FBRL_SOURCE_DIR) + "/domains/data/" + name;
}

TEST(PomdpxClassic, HandWrittenTigerEqualsTheCassandraFile) {
  const fbrl::domains::FactoredDomain x =
      fbrl::domains::read_pomdpx_file(data("tiger_appl.pomdpx"));
  const fbrl::domains::FlatPomdp c = fbrl::domains::read_pomdp_file(data("tiger.95.pomdp"));
  EXPECT_EQ(x.name, "tiger_appl");
  EXPECT_DOUBLE_EQ(x.discount, c.discount());
  ASSERT_EQ(x.state_space.size(), c.num_states());
  ASSERT_EQ(x.num_actions, c.num_actions());
  ASSERT_EQ(x.observation_space.size(), c.num_observations());
  EXPECT_EQ(x.state_space.variable(0).name, "tiger");  // tiger_0 / tiger_1
  EXPECT_EQ(x.action_names, (std::vector<std::string>{"listen", "open-left", "open-right"}));
  const fbrl::domains::TabularPrior t = fbrl::domains::make_tabular_truth(x);
  std::vector<int> s(1), s2(1);
  for (int a = 0; a < c.num_actions(); ++a) {
    for (int i = 0; i < c.num_states(); ++i) {
      for (int j = 0; j < c.num_states(); ++j) {
        SCOPED_TRACE("a " + std::to_string(a) + " s " + std::to_string(i) + " s' " +
                     std::to_string(j));
        EXPECT_DOUBLE_EQ(t.transitions.at(t.transition_row(i, a), j),
                         c.transition_probability(i, a, j));
        s[0] = i;
        s2[0] = j;
        EXPECT_DOUBLE_EQ(x.reward(s, a, s2), c.reward(i, a, j, 0));
        EXPECT_EQ(x.terminal(s, a, s2), c.terminal(i, a, j));
      }
      for (int o = 0; o < c.num_observations(); ++o) {
        EXPECT_DOUBLE_EQ(t.observations.at(t.observation_row(a, i), o),
                         c.observation_probability(a, i, o));
      }
    }
  }
  for (int i = 0; i < c.num_states(); ++i) EXPECT_DOUBLE_EQ(t.start[i], c.start_probability(i));
}

}  // namespace
