// The PomdpX reader and writer: a hand-written Tiger file against its definition, the fully
// observed and summed-reward corners, the errors (element and line), and the round trip of every
// built-in factored domain, CPT by CPT.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/domains/collision_avoidance.hpp"
#include "fbrl/domains/gridworld.hpp"
#include "fbrl/domains/pomdpx.hpp"
#include "fbrl/domains/sysadmin.hpp"
#include "fbrl/domains/tiger.hpp"

namespace {

using fbrl::ParseError;
using fbrl::domains::FactoredDomain;
using fbrl::domains::pomdpx_string;
using fbrl::domains::read_pomdpx_file;
using fbrl::domains::read_pomdpx_string;

std::string corpus(const std::string& name) {
  return std::string(FBRL_SOURCE_DIR) + "/tests/fuzz/corpus_pomdpx/" + name;
}

double cpt(const FactoredDomain& d, int action, int output, std::vector<int> values) {
  const fbrl::bn::Network& net = d.true_model[static_cast<std::size_t>(action)];
  const int config = net.structure().parent_config(output, values);
  return net.table(output).expected(
      config, values[static_cast<std::size_t>(d.num_state_features() + output)]);
}

TEST(Pomdpx, TigerFileMatchesItsDefinition) {
  const FactoredDomain d = read_pomdpx_file(corpus("tiger.pomdpx"));
  EXPECT_EQ(d.name, "tiger");
  ASSERT_EQ(d.num_state_features(), 1);
  EXPECT_EQ(d.state_space.variable(0).name, "tiger");  // tiger_0 / tiger_1
  EXPECT_EQ(d.observation_space.variable(0).name, "obs_sensor");
  EXPECT_EQ(d.action_names, (std::vector<std::string>{"listen", "open-left", "open-right"}));
  EXPECT_DOUBLE_EQ(d.discount, 0.95);
  // Nodes: 0 tiger, 1 tiger', 2 hear. Listen keeps the tiger, the doors reset it.
  for (int t = 0; t < 2; ++t) {
    for (int t2 = 0; t2 < 2; ++t2) {
      EXPECT_DOUBLE_EQ(cpt(d, 0, 0, {t, t2, 0}), t == t2 ? 1.0 : 0.0);
      EXPECT_DOUBLE_EQ(cpt(d, 1, 0, {t, t2, 0}), 0.5);
      EXPECT_DOUBLE_EQ(cpt(d, 2, 0, {t, t2, 0}), 0.5);
      EXPECT_DOUBLE_EQ(cpt(d, 0, 1, {0, t, t2}), t == t2 ? 0.85 : 0.15);
      EXPECT_DOUBLE_EQ(cpt(d, 1, 1, {0, t, t2}), 0.5);
    }
  }
  // Without fbrl-parents an action has the declared parents its rows depend on: listening keeps
  // the tiger and hears it; a door resets it and hears nothing about it.
  EXPECT_EQ(d.true_structure[0].parents(0).size(), 1U);
  EXPECT_EQ(d.true_structure[0].parents(1).size(), 1U);
  EXPECT_TRUE(d.true_structure[1].parents(0).empty());
  EXPECT_TRUE(d.true_structure[1].parents(1).empty());
  const std::vector<int> left{0};
  const std::vector<int> right{1};
  EXPECT_DOUBLE_EQ(d.reward(left, 0, left), -1.0);
  EXPECT_DOUBLE_EQ(d.reward(left, 1, right), -100.0);
  EXPECT_DOUBLE_EQ(d.reward(right, 1, right), 10.0);
  EXPECT_DOUBLE_EQ(d.reward(left, 2, left), 10.0);
  EXPECT_DOUBLE_EQ(d.reward(right, 2, left), -100.0);
  EXPECT_FALSE(d.terminal(left, 1, left));
  EXPECT_DOUBLE_EQ(d.reward_range, 110.0);
  EXPECT_DOUBLE_EQ(d.start.table(0).expected(0, 0), 0.5);
}

TEST(Pomdpx, FullyObservedVariablesAndSummedRewards) {
  const FactoredDomain d = read_pomdpx_file(corpus("fully_observed.pomdpx"));
  // pos is fully observed: an observation feature `pos_1` with an identity CPT after `o`.
  ASSERT_EQ(d.num_observation_features(), 2);
  EXPECT_EQ(d.observation_space.variable(1).name, "pos_1");
  EXPECT_EQ(d.action_names, (std::vector<std::string>{"a0", "a1"}));
  // Nodes: 0 pos, 1 rock, 2 pos', 3 rock', 4 o, 5 pos observed.
  EXPECT_DOUBLE_EQ(cpt(d, 1, 3, {0, 0, 2, 1, 0, 2}), 1.0);
  EXPECT_DOUBLE_EQ(cpt(d, 1, 3, {0, 0, 2, 0, 0, 0}), 0.0);
  EXPECT_DOUBLE_EQ(cpt(d, 0, 1, {0, 0, 0, 0, 0, 0}), 0.9);  // rock stays good at s0 w.p. 0.9
  EXPECT_DOUBLE_EQ(cpt(d, 0, 1, {0, 1, 0, 1, 0, 0}), 1.0);  // bad stays bad
  EXPECT_DOUBLE_EQ(cpt(d, 0, 2, {0, 0, 0, 1, 1, 0}), 0.7);  // o = ob | rock' = bad
  // The start: pos = s1, rock uniform; the file lists pos as rock's parent, with '*' only, so the
  // family leaves it out.
  EXPECT_DOUBLE_EQ(d.start.table(0).expected(0, 1), 1.0);
  EXPECT_TRUE(d.start.structure().parents(1).empty());
  // r1 + r2: -1 for a1, +10 when pos' = 2 and rock = good.
  const std::vector<int> s{1, 0};
  const std::vector<int> s2{2, 0};
  EXPECT_DOUBLE_EQ(d.reward(s, 1, s2), 9.0);
  EXPECT_DOUBLE_EQ(d.reward(s, 0, s), 0.0);
}

// Replaces the first occurrence of `from` in the Tiger file by `to` and expects a ParseError
// whose message contains `expected` (the element and the line).
void expect_error(const std::string& from, const std::string& to, const std::string& expected) {
  std::string text;
  {
    std::FILE* f = std::fopen(corpus("tiger.pomdpx").c_str(), "rb");
    ASSERT_NE(f, nullptr);
    char buffer[4096];
    std::size_t got = 0;
    while ((got = std::fread(buffer, 1, sizeof buffer, f)) > 0) text.append(buffer, got);
    std::fclose(f);
  }
  const auto at = text.find(from);
  ASSERT_NE(at, std::string::npos) << from;
  text.replace(at, from.size(), to);
  try {
    (void)read_pomdpx_string(text, "t.pomdpx");
    FAIL() << "accepted: " << to;
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find(expected), std::string::npos)
        << "message: " << e.what() << "\nexpected: " << expected;
  }
}

TEST(Pomdpx, ErrorsNameTheFileLineAndElement) {
  // A row that does not sum to one (line 38 opens the observation table).
  expect_error("0.15 0.85", "0.15 0.80",
               "t.pomdpx:38: <CondProb>: the row of 'obs_sensor' given action_agent=listen "
               "tiger_1=tiger-right sums to 0.95");
  expect_error("<Parent>action_agent tiger_1</Parent>", "<Parent>action_agent tigre_1</Parent>",
               "t.pomdpx:40: <Parent>: unknown variable 'tigre_1'");
  expect_error("listen tiger-left hear-left", "listen tiger-middle hear-left",
               "t.pomdpx:42: <Instance>: 'tiger-middle' is not a value of 'tiger_1'");
  expect_error("<Instance>open-right -</Instance>", "<Instance>open-right</Instance>",
               "<Instance>: has 1 values, expected 2");
  expect_error("<Parent>action_agent tiger_0</Parent>", "<Parent>action_agent tiger_1</Parent>",
               "t.pomdpx:29: <Parent>: 'tiger_1' is a parent of itself");
  expect_error("<Parent>action_agent tiger_1</Parent>", "<Parent>action_agent tiger_0</Parent>",
               "'tiger_0' cannot be a parent of 'obs_sensor'");
  expect_error("<StateTransitionFunction>\n  <CondProb>",
               "<StateTransitionFunction>\n  <Foo/><CondProb>",
               "t.pomdpx:27: <Foo>: unexpected in <StateTransitionFunction>");
  expect_error("<Var>tiger_1</Var>", "<Var>obs_sensor</Var>",
               "'obs_sensor' is not a current-slice state variable");
  expect_error("<Parameter type=\"TBL\">\n      <Entry><Instance>-</Instance>",
               "<Parameter type=\"DD\">\n      <Entry><Instance>-</Instance>",
               "t.pomdpx:21: <Parameter>: type=\"DD\" (decision diagrams) is not supported");
  expect_error("<ObsFunction>", "<ObsFunctio>", "t.pomdpx:49: Start-end tags mismatch");
  expect_error("<Discount>0.95</Discount>", "", "<pomdpx>: has no <Discount>");
  expect_error("<RewardFunction>", "<RewardFunction></RewardFunction><Foo>", "");
}

// A two-variable model whose transition section is `transitions`.
std::string two_variables(const std::string& transitions) {
  return R"(<pomdpx><Discount>0.9</Discount><Variable>
  <StateVar vnamePrev="x_0" vnameCurr="x_1"><NumValues>2</NumValues></StateVar>
  <StateVar vnamePrev="y_0" vnameCurr="y_1"><NumValues>2</NumValues></StateVar>
  <ActionVar vname="a"><NumValues>1</NumValues></ActionVar><RewardVar vname="r"/></Variable>
<InitialStateBelief>
  <CondProb><Var>x_0</Var><Parent>null</Parent><Parameter><Entry><Instance>-</Instance><ProbTable>uniform</ProbTable></Entry></Parameter></CondProb>
  <CondProb><Var>y_0</Var><Parent>null</Parent><Parameter><Entry><Instance>-</Instance><ProbTable>uniform</ProbTable></Entry></Parameter></CondProb>
</InitialStateBelief>
<StateTransitionFunction>
)" + transitions +
         R"(
</StateTransitionFunction>
<RewardFunction><Func><Var>r</Var><Parent>null</Parent><Parameter><Entry><Instance></Instance><ValueTable>1</ValueTable></Entry></Parameter></Func></RewardFunction>
</pomdpx>)";
}

std::string error_of(const std::string& text) {
  try {
    (void)read_pomdpx_string(text, "m.pomdpx");
  } catch (const ParseError& e) {
    return e.what();
  }
  return "accepted";
}

TEST(Pomdpx, MissingFunctionsAndCyclesAreNamed) {
  const std::string x_from_x =
      R"(<CondProb><Var>x_1</Var><Parent>x_0</Parent><Parameter><Entry><Instance>- -</Instance><ProbTable>identity</ProbTable></Entry></Parameter></CondProb>)";
  EXPECT_EQ(error_of(two_variables(x_from_x)),
            "m.pomdpx:9: <StateTransitionFunction>: missing the <CondProb> of a current-slice "
            "state variable 'y_1'");
  const std::string x_from_y =
      R"(<CondProb><Var>x_1</Var><Parent>y_1</Parent><Parameter><Entry><Instance>- -</Instance><ProbTable>identity</ProbTable></Entry></Parameter></CondProb>)";
  const std::string y_from_x =
      "\n"
      R"(<CondProb><Var>y_1</Var><Parent>x_1</Parent><Parameter><Entry><Instance>- -</Instance><ProbTable>identity</ProbTable></Entry></Parameter></CondProb>)";
  const std::string cycle = error_of(two_variables(x_from_y + y_from_x));
  EXPECT_NE(cycle.find("m.pomdpx:11: <CondProb>: a cycle among current-slice variables"),
            std::string::npos)
      << cycle;
  EXPECT_EQ(error_of(two_variables(x_from_x + y_from_x.substr(0, 1) + x_from_x)),
            "m.pomdpx:11: <CondProb>: 'x_1' is defined twice");
}

void expect_same_model(const FactoredDomain& a, const FactoredDomain& b) {
  EXPECT_TRUE(a.state_space == b.state_space);
  EXPECT_TRUE(a.observation_space == b.observation_space);
  EXPECT_EQ(a.action_names, b.action_names);
  EXPECT_EQ(a.discount, b.discount);
  ASSERT_EQ(a.true_model.size(), b.true_model.size());
  for (std::size_t act = 0; act < a.true_model.size(); ++act) {
    for (int j = 0; j < a.true_model[act].num_outputs(); ++j) {
      SCOPED_TRACE("action " + std::to_string(act) + " output " + std::to_string(j));
      const auto pa = a.true_model[act].structure().parents(j);
      const auto pb = b.true_model[act].structure().parents(j);
      EXPECT_TRUE(std::equal(pa.begin(), pa.end(), pb.begin(), pb.end()));
      EXPECT_TRUE(a.true_model[act].table(j) == b.true_model[act].table(j));
    }
    EXPECT_TRUE(a.true_structure[act] == b.true_structure[act]);
  }
  EXPECT_TRUE(a.start == b.start);
  // Reward and terminal over every (s, a, s').
  const std::int64_t S = a.state_space.size();
  std::vector<int> s(static_cast<std::size_t>(a.num_state_features()));
  std::vector<int> s2 = s;
  int differences = 0;
  for (std::int64_t x = 0; x < S; ++x) {
    a.state_space.decode(x, s);
    for (std::int64_t y = 0; y < S; ++y) {
      a.state_space.decode(y, s2);
      for (int act = 0; act < a.num_actions; ++act) {
        differences += a.reward(s, act, s2) != b.reward(s, act, s2);
        differences += a.terminal(s, act, s2) != b.terminal(s, act, s2);
      }
    }
  }
  EXPECT_EQ(differences, 0);
}

TEST(Pomdpx, BuiltInDomainsRoundTripCptByCpt) {
  std::vector<FactoredDomain> domains;
  domains.push_back(fbrl::domains::make_tiger());
  domains.push_back(fbrl::domains::make_factored_tiger());
  domains.push_back(fbrl::domains::make_tiger({.k = 2, .episodic = false}));
  domains.push_back(fbrl::domains::make_collision_avoidance());
  domains.push_back(fbrl::domains::make_gridworld());
  domains.push_back(fbrl::domains::make_sysadmin({.machines = 4, .topology = "star"}));
  for (const FactoredDomain& d : domains) {
    SCOPED_TRACE(d.name);
    const std::string text = pomdpx_string(d);
    fbrl::domains::PomdpxReadOptions options;
    options.horizon = d.horizon;
    const FactoredDomain back = read_pomdpx_string(text, d.name + ".pomdpx", options);
    expect_same_model(d, back);
    // Writing the result again gives the same text.
    EXPECT_EQ(pomdpx_string(back), text);
  }
}

// --- files as other tools write them -------------------------------------------------------------

// A one-variable model whose transition row is `row` (two numbers) and whose observation table is
// `obs`.
std::string one_variable(const std::string& row, const std::string& obs = "1 0 0 1") {
  return R"(<?xml version="1.0"?>
<pomdpx><Discount>0.9</Discount><Variable>
  <StateVar vnamePrev="x_0" vnameCurr="x_1"><NumValues>2</NumValues></StateVar>
  <ObsVar vname="o"><NumValues>2</NumValues></ObsVar>
  <ActionVar vname="a"><NumValues>1</NumValues></ActionVar><RewardVar vname="r"/></Variable>
<InitialStateBelief><CondProb><Var>x_0</Var><Parent>null</Parent><Parameter><Entry><Instance>-</Instance><ProbTable>uniform</ProbTable></Entry></Parameter></CondProb></InitialStateBelief>
<StateTransitionFunction><CondProb><Var>x_1</Var><Parent>x_0</Parent><Parameter>
  <Entry><Instance>s0 -</Instance><ProbTable>)" +
         row + R"(</ProbTable></Entry>
  <Entry><Instance>s1 -</Instance><ProbTable>0 1</ProbTable></Entry></Parameter></CondProb>
</StateTransitionFunction>
<ObsFunction><CondProb><Var>o</Var><Parent>x_1</Parent><Parameter><Entry><Instance>- -</Instance><ProbTable>)" +
         obs + R"(</ProbTable></Entry></Parameter></CondProb></ObsFunction>
<RewardFunction><Func><Var>r</Var><Parent>null</Parent><Parameter><Entry><Instance></Instance><ValueTable>1</ValueTable></Entry></Parameter></Func></RewardFunction>
</pomdpx>)";
}

TEST(Pomdpx, ACommentInsideATableDoesNotCutIt) {
  // Without the comment's second half the table would have 2 numbers for 4 cells.
  const FactoredDomain d = read_pomdpx_string(one_variable("0.5 0.5", "1 0 <!-- c --> 0 1"), "c");
  EXPECT_DOUBLE_EQ(cpt(d, 0, 1, {0, 1, 1}), 1.0);  // o = s1 | x' = s1
  EXPECT_DOUBLE_EQ(cpt(d, 0, 1, {0, 1, 0}), 0.0);
}

TEST(Pomdpx, RowsWithinTheToleranceAreRenormalisedAndCounted) {
  // SARSOP's files have rows like 0.85 0.1499 (off by 1e-4).
  const std::string text = one_variable("0.85 0.1499");
  EXPECT_NE(error_of(text).find("sums to 0.9999, not 1"), std::string::npos) << error_of(text);
  fbrl::domains::PomdpxReadOptions options;
  options.tolerance = 1e-3;
  std::int64_t renormalised = 0;
  options.renormalised = &renormalised;
  const FactoredDomain d = read_pomdpx_string(text, "t", options);
  EXPECT_EQ(renormalised, 1);
  // Exactly 0.85 / 0.9999 and 0.1499 / 0.9999 (double rounding of one division each).
  EXPECT_DOUBLE_EQ(cpt(d, 0, 0, {0, 0}), 0.85 / 0.9999);
  EXPECT_DOUBLE_EQ(cpt(d, 0, 0, {0, 1}), 0.1499 / 0.9999);
  // A row far off stays an error under the wider tolerance.
  EXPECT_THROW((void)read_pomdpx_string(one_variable("0.85 0.1"), "t", options), ParseError);
}

TEST(Pomdpx, AFileReadAndWrittenAgainWithFullyObservedVariablesReadsBack) {
  const FactoredDomain d = read_pomdpx_file(corpus("fully_observed.pomdpx"));
  const std::string text = pomdpx_string(d);
  // pos is written back as fullyObs, not as an observation variable named like its current slice.
  EXPECT_NE(text.find(R"(vnameCurr="pos_1" fullyObs="true")"), std::string::npos) << text;
  EXPECT_EQ(text.find(R"(<ObsVar vname="pos_1")"), std::string::npos) << text;
  const FactoredDomain again = read_pomdpx_string(text, "again.pomdpx");
  ASSERT_EQ(again.num_observation_features(), d.num_observation_features());
  EXPECT_EQ(again.observation_space.variable(1).name, "pos_1");
  EXPECT_EQ(pomdpx_string(again), text);  // and once more: the same file
}

TEST(Pomdpx, AFileIsParsedOncePerContent) {
  const std::string path = std::string(FBRL_SOURCE_DIR) + "/tests/fuzz/corpus_pomdpx/tiger.pomdpx";
  const FactoredDomain first = read_pomdpx_file(path);
  const std::int64_t parsed = fbrl::domains::pomdpx_files_parsed();
  const FactoredDomain second = read_pomdpx_file(path);
  EXPECT_EQ(fbrl::domains::pomdpx_files_parsed(), parsed);  // from the cache
  EXPECT_EQ(pomdpx_string(first), pomdpx_string(second));
  EXPECT_EQ(second.name, "tiger");
  // Another discount is applied to the cached parse.
  fbrl::domains::PomdpxReadOptions discounted;
  discounted.discount = 0.5;
  discounted.discount_overrides_file = true;
  EXPECT_EQ(read_pomdpx_file(path, discounted).discount, 0.5);
  EXPECT_EQ(read_pomdpx_file(path).discount, first.discount);
  EXPECT_EQ(fbrl::domains::pomdpx_files_parsed(), parsed);
  // Other options are another domain: parsed again.
  fbrl::domains::PomdpxReadOptions options;
  options.horizon = 7;
  EXPECT_EQ(read_pomdpx_file(path, options).horizon, 7);
  EXPECT_EQ(fbrl::domains::pomdpx_files_parsed(), parsed + 1);
}

TEST(Pomdpx, TheEpisodeEndIsAlsoAnAbsorbingZeroRewardStateForOtherReaders) {
  fbrl::domains::TigerParams params;
  params.episodic = true;  // opening a door ends the episode
  const FactoredDomain d = fbrl::domains::make_tiger(params);
  const std::string text = pomdpx_string(d);
  // fbrl reads its own file back as it was: the end variable is dropped, the terminal kept.
  const FactoredDomain back = read_pomdpx_string(text, "t.pomdpx");
  ASSERT_EQ(back.num_state_features(), d.num_state_features());
  // What a reader without fbrl's extensions sees: no <TerminalFunction>, no marker attribute.
  std::string plain = text;
  const auto from = plain.find("<!-- fbrl extension");
  ASSERT_NE(from, std::string::npos);
  plain.erase(from, plain.find("</TerminalFunction>") + 19 - from);
  const std::string marker = R"( fbrl-episode-end="true")";
  ASSERT_NE(plain.find(marker), std::string::npos);
  plain.erase(plain.find(marker), marker.size());
  const FactoredDomain other = read_pomdpx_string(plain, "plain.pomdpx");
  const int n = d.num_state_features();
  ASSERT_EQ(other.num_state_features(), n + 1);  // the end variable, last
  EXPECT_EQ(other.state_space.variable(n).states, (std::vector<std::string>{"running", "ended"}));
  // ... and, an absorbing state that earns nothing, the episode's end there too.
  // Every (s, a, s') by enumeration: while running, the end variable becomes `ended` exactly
  // when fbrl's terminal function says so and the reward is fbrl's; once ended, it stays ended
  // and every step is worth 0 (so every policy's value is the episodic domain's).
  const std::int64_t S = d.state_space.size();
  std::vector<int> s(static_cast<std::size_t>(n));
  std::vector<int> s2(static_cast<std::size_t>(n));
  for (int a = 0; a < d.num_actions; ++a) {
    const fbrl::bn::Network& net = other.true_model[static_cast<std::size_t>(a)];
    for (std::int64_t x = 0; x < S; ++x) {
      d.state_space.decode(x, s);
      for (std::int64_t y = 0; y < S; ++y) {
        d.state_space.decode(y, s2);
        for (const int end : {0, 1}) {
          std::vector<int> e(s.begin(), s.end());
          e.push_back(end);
          std::vector<int> e2(s2.begin(), s2.end());
          e2.push_back(1);
          const double ends_now = d.terminal(s, a, s2) ? 1.0 : 0.0;
          // P(end' = ended | s, a, s'), from the end variable's CPT.
          std::vector<int> values = e;
          values.insert(values.end(), e2.begin(), e2.end());
          values.resize(static_cast<std::size_t>(other.num_nodes()), 0);
          const int config = net.structure().parent_config(n, values);
          EXPECT_DOUBLE_EQ(net.table(n).expected(config, 1), end == 1 ? 1.0 : ends_now);
          e2.back() = end == 1 ? 1 : static_cast<int>(ends_now);
          EXPECT_DOUBLE_EQ(other.reward(e, a, e2), end == 1 ? 0.0 : d.reward(s, a, s2));
          EXPECT_EQ(other.terminal(e, a, e2), e2.back() == 1);
        }
      }
    }
  }
}

// A model whose x_1 table lists the parents a, x_0, y_0 and z_0, while its rows depend on a and x_0
// only (and on x_0 under action a0 only). `wildcards`: the entries give y_0 and z_0 as '*' (as
// SARSOP's files do); otherwise one entry lists every row of the full table.
std::string ignored_parents(bool wildcards) {
  const std::string x_entries =
      wildcards ? R"(<Entry><Instance>a0 s0 * * -</Instance><ProbTable>0.8 0.2</ProbTable></Entry>
    <Entry><Instance>a0 s1 * * -</Instance><ProbTable>0.3 0.7</ProbTable></Entry>
    <Entry><Instance>a1 * * * -</Instance><ProbTable>uniform</ProbTable></Entry>)"
                : [] {
                    // a, x, y, z (3 values), x': the last fastest.
                    std::string rows;
                    for (int a = 0; a < 2; ++a)
                      for (int x = 0; x < 2; ++x)
                        for (int yz = 0; yz < 6; ++yz)
                          rows += a == 1 ? "0.5 0.5 " : x == 0 ? "0.8 0.2 " : "0.3 0.7 ";
                    return "<Entry><Instance>- - - - -</Instance><ProbTable>" + rows +
                           "</ProbTable></Entry>";
                  }();
  auto uniform = [](const std::string& var) {
    return "<CondProb><Var>" + var +
           "</Var><Parent>null</Parent><Parameter><Entry><Instance>-</Instance><ProbTable>uniform"
           "</ProbTable></Entry></Parameter></CondProb>\n";
  };
  return R"(<pomdpx><Discount>0.9</Discount><Variable>
  <StateVar vnamePrev="x_0" vnameCurr="x_1"><NumValues>2</NumValues></StateVar>
  <StateVar vnamePrev="y_0" vnameCurr="y_1"><NumValues>2</NumValues></StateVar>
  <StateVar vnamePrev="z_0" vnameCurr="z_1"><NumValues>3</NumValues></StateVar>
  <ObsVar vname="o"><NumValues>2</NumValues></ObsVar>
  <ActionVar vname="a"><NumValues>2</NumValues></ActionVar><RewardVar vname="r"/></Variable>
<InitialStateBelief>)" +
         uniform("x_0") + uniform("y_0") + uniform("z_0") + R"(</InitialStateBelief>
<StateTransitionFunction>
  <CondProb><Var>x_1</Var><Parent>a x_0 y_0 z_0</Parent><Parameter>
    )" + x_entries +
         R"(
  </Parameter></CondProb>
  <CondProb><Var>y_1</Var><Parent>a y_0 x_0</Parent><Parameter><Entry><Instance>* - * -</Instance><ProbTable>identity</ProbTable></Entry></Parameter></CondProb>
)" + uniform("z_1") +
         R"(</StateTransitionFunction>
<ObsFunction><CondProb><Var>o</Var><Parent>x_1</Parent><Parameter><Entry><Instance>- -</Instance><ProbTable>identity</ProbTable></Entry></Parameter></CondProb></ObsFunction>
<RewardFunction><Func><Var>r</Var><Parent>a x_0 y_0</Parent><Parameter><Entry><Instance>a0 s1 *</Instance><ValueTable>5</ValueTable></Entry></Parameter></Func></RewardFunction>
</pomdpx>)";
}

TEST(Pomdpx, ParentsTheRowsIgnoreAreLeftOutOfTheFamily) {
  // P(x' = 1 | a, x), the table the file gives over (a, x, y, z).
  auto p_x1 = [](int a, int x) { return a == 1 ? 0.5 : x == 0 ? 0.2 : 0.7; };
  for (const bool wildcards : {true, false}) {
    SCOPED_TRACE(wildcards ? "wildcards" : "full table");
    const FactoredDomain d = read_pomdpx_string(ignored_parents(wildcards), "m.pomdpx");
    ASSERT_EQ(d.num_state_features(), 3);
    // Nodes: 0 x, 1 y, 2 z, 3 x', 4 y', 5 z', 6 o. The parent that matters (x) is kept where it
    // matters (action a0); y and z are nowhere; y' keeps y.
    auto parents = [&](int a, int output) {
      const auto p = d.true_structure[static_cast<std::size_t>(a)].parents(output);
      return std::vector<int>(p.begin(), p.end());
    };
    EXPECT_EQ(parents(0, 0), (std::vector<int>{0}));
    EXPECT_TRUE(d.true_structure[1].parents(0).empty());
    for (int a = 0; a < 2; ++a) {
      EXPECT_EQ(parents(a, 1), (std::vector<int>{1}));
      EXPECT_EQ(d.true_model[static_cast<std::size_t>(a)].table(0).num_configs(), a == 0 ? 2 : 1);
    }
    // The probabilities of every assignment are the full table's.
    for (int a = 0; a < 2; ++a)
      for (int x = 0; x < 2; ++x)
        for (int y = 0; y < 2; ++y)
          for (int z = 0; z < 3; ++z)
            for (int x2 = 0; x2 < 2; ++x2) {
              const double p = x2 == 1 ? p_x1(a, x) : 1.0 - p_x1(a, x);
              EXPECT_DOUBLE_EQ(cpt(d, a, 0, {x, y, z, x2, 0, 0, 0}), p);
              EXPECT_DOUBLE_EQ(cpt(d, a, 1, {x, y, z, x2, y, 0, 0}), 1.0);
            }
    // The reward ignores y: 5 for (a0, x = 1), 0 elsewhere.
    for (int a = 0; a < 2; ++a)
      for (int x = 0; x < 2; ++x)
        for (int y = 0; y < 2; ++y) {
          const std::vector<int> s{x, y, 0};
          EXPECT_DOUBLE_EQ(d.reward(s, a, s), a == 0 && x == 1 ? 5.0 : 0.0);
        }
  }
  // With wildcards the full table of x_1 (48 cells) is never allocated: under a limit of 40 cells
  // the file is read (30 cells in all once y and z are left out), the full-table form is not.
  fbrl::domains::PomdpxReadOptions small;
  small.max_entries = 40;
  EXPECT_NO_THROW((void)read_pomdpx_string(ignored_parents(true), "m.pomdpx", small));
  EXPECT_THROW((void)read_pomdpx_string(ignored_parents(false), "m.pomdpx", small), ParseError);
}

}  // namespace
