// The Cassandra .pomdp reader: the classic Tiger file against the built-in flat Tiger, every
// form of entry, the lenient corners of real files, and the errors (with their line numbers).
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/domains/flat_pomdp.hpp"
#include "fbrl/domains/pomdp_reader.hpp"
#include "fbrl_test.hpp"

namespace {

using fbrl::domains::FlatPomdp;
using fbrl::domains::PomdpReadOptions;
using fbrl::domains::read_pomdp;
using fbrl::domains::read_pomdp_file;
using fbrl::domains::read_pomdp_string;

// Tony Cassandra's tiger.aug.pomdp, as published with pomdp-solve (Kaelbling, Littman and
// Cassandra's Tiger problem), written out here from its definition.
const char* const kTigerFile = R"(# The tiger problem
discount: 0.95
values: reward
states: tiger-left tiger-right
actions: listen open-left open-right
observations: tiger-left tiger-right

T:listen
identity

T:open-left
uniform

T:open-right
uniform

O:listen
0.85 0.15
0.15 0.85

O:open-left
uniform

O:open-right
uniform

R:listen : * : * : * -1

R:open-left : tiger-left : * : * -100

R:open-left : tiger-right : * : * 10

R:open-right : tiger-left : * : * 10

R:open-right : tiger-right : * : * -100
)";

FlatPomdp parse(const std::string& text, const PomdpReadOptions& options = {}) {
  return read_pomdp_string(text, "test.pomdp", options);
}

/// Expects `text` to be rejected with a ParseError at `line` whose message contains `needle`.
void expect_parse_error(const std::string& text, int line, const std::string& needle,
                        const PomdpReadOptions& options = {}) {
  try {
    (void)parse(text, options);
    ADD_FAILURE() << "accepted; expected an error at line " << line << " containing \"" << needle
                  << "\"";
  } catch (const fbrl::ParseError& e) {
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    // A file-level error (line 0) names the file without a line.
    const std::string prefix =
        line > 0 ? "test.pomdp:" + std::to_string(line) + ": " : std::string("test.pomdp: ");
    EXPECT_EQ(std::string(e.what()).rfind(prefix, 0), 0U) << e.what();
  }
}

/// Every probability, reward and episode end of `a` and `b` agree, actions matched by name.
void expect_same_model(const FlatPomdp& a, const FlatPomdp& b) {
  ASSERT_EQ(a.num_states(), b.num_states());
  ASSERT_EQ(a.num_actions(), b.num_actions());
  ASSERT_EQ(a.num_observations(), b.num_observations());
  EXPECT_DOUBLE_EQ(a.discount(), b.discount());
  for (int s = 0; s < a.num_states(); ++s) {
    EXPECT_EQ(a.state_name(s), b.state_name(s));
    EXPECT_DOUBLE_EQ(a.start_probability(s), b.start_probability(s));
  }
  for (int o = 0; o < a.num_observations(); ++o) {
    EXPECT_EQ(a.observation_name(o), b.observation_name(o));
  }
  for (int ia = 0; ia < a.num_actions(); ++ia) {
    const int ib = b.find_action(a.action_name(ia));
    ASSERT_GE(ib, 0) << a.action_name(ia);
    for (int s = 0; s < a.num_states(); ++s) {
      EXPECT_EQ(a.is_reset(s, ia), b.is_reset(s, ib));
      EXPECT_DOUBLE_EQ(a.expected_reward(s, ia), b.expected_reward(s, ib));
      for (int next = 0; next < a.num_states(); ++next) {
        EXPECT_DOUBLE_EQ(a.transition_probability(s, ia, next),
                         b.transition_probability(s, ib, next));
        EXPECT_EQ(a.terminal(s, ia, next), b.terminal(s, ib, next));
        for (int o = 0; o < a.num_observations(); ++o) {
          EXPECT_DOUBLE_EQ(a.reward(s, ia, next, o), b.reward(s, ib, next, o));
        }
      }
    }
    for (int next = 0; next < a.num_states(); ++next) {
      for (int o = 0; o < a.num_observations(); ++o) {
        EXPECT_DOUBLE_EQ(a.observation_probability(ia, next, o),
                         b.observation_probability(ib, next, o));
      }
    }
  }
}

// --- Tiger -----------------------------------------------------------------------------------

TEST(PomdpReader, ClassicTigerFileIsTheBuiltInTiger) {
  const FlatPomdp file = parse(kTigerFile);
  EXPECT_EQ(file.action_name(0), "listen");  // the file's own order
  // The file is the continuing Tiger: opening a door re-places the tiger uniformly.
  expect_same_model(file, fbrl::domains::flat_tiger({.episodic = false}));
}

TEST(PomdpReader, TigerWithResetRowsIsTheEpisodicTiger) {
  std::string text = kTigerFile;
  const auto replace = [&](const std::string& from, const std::string& to) {
    const auto at = text.find(from);
    ASSERT_NE(at, std::string::npos);
    text.replace(at, from.size(), to);
  };
  replace("T:open-left\nuniform", "T:open-left : * reset");
  replace("T:open-right\nuniform", "T: open-right : *\nreset");
  const FlatPomdp file = parse(text);
  const FlatPomdp tiger = fbrl::domains::flat_tiger();
  for (int s = 0; s < 2; ++s) {
    EXPECT_TRUE(file.is_reset(s, 1));
    EXPECT_TRUE(file.terminal(s, 1, 0));
    EXPECT_FALSE(file.terminal(s, 0, s));
  }
  // The built-in Tiger marks its door rows terminal without calling them resets.
  const int left = tiger.find_action("open-left");
  EXPECT_FALSE(tiger.is_reset(0, left));
  for (int s = 0; s < 2; ++s) {
    for (int next = 0; next < 2; ++next) {
      for (const char* name : {"listen", "open-left", "open-right"}) {
        const int fa = file.find_action(name);
        const int ta = tiger.find_action(name);
        EXPECT_DOUBLE_EQ(file.transition_probability(s, fa, next),
                         tiger.transition_probability(s, ta, next));
        EXPECT_EQ(file.terminal(s, fa, next), tiger.terminal(s, ta, next));
        EXPECT_DOUBLE_EQ(file.reward(s, fa, next, 0), tiger.reward(s, ta, next, 0));
      }
    }
  }
  // Continuing reading: a reset only redraws the state.
  PomdpReadOptions continuing;
  continuing.reset_ends_episode = false;
  const FlatPomdp c = parse(text, continuing);
  EXPECT_TRUE(c.is_reset(0, 1));
  EXPECT_FALSE(c.terminal(0, 1, 0));
}

TEST(PomdpReader, ReadsFilesAndStreams) {
  const std::string path = ::testing::TempDir() + "fbrl_tiger_test.pomdp";
  {
    std::ofstream out(path);
    out << kTigerFile;
  }
  const FlatPomdp from_file = read_pomdp_file(path);
  std::istringstream in(kTigerFile);
  const FlatPomdp from_stream = read_pomdp(in, "stream");
  expect_same_model(from_file, from_stream);
  std::remove(path.c_str());
  try {
    (void)read_pomdp_file(path + ".missing");
    ADD_FAILURE() << "opened a missing file";
  } catch (const fbrl::ParseError& e) {
    EXPECT_EQ(e.line(), 0);
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos);
  }
}

// --- entries ---------------------------------------------------------------------------------

const char* const kHeader3 =
    "discount: 0.9\n"
    "states: 3\n"
    "actions: a b\n"
    "observations: 2\n";

TEST(PomdpReader, WildcardsAndOverrides) {
  const FlatPomdp m = parse(std::string(kHeader3) + R"(
T: * identity            # the general rule
T: b : * : * 0           # action b: clear every cell ...
T: b : * : 0 1.0         # ... then every state goes to 0
T: b : 2                 # exception: a row
0.0 0.25 0.75
T: a : 1 : 1 0.5
T: a : 1 : 2 0.5
O: * : * : * 0.5
O: a : 2 : 0 0.9
O: a : 2 : 1 0.1
R: * : * : * : * 1
R: b : * : * : 1 5       # observation-dependent
R: a : 0 : 1 -3 -4       # a row over observations
R: a : 1                 # a matrix over (s', o)
0 1
10 11
20 21
R: b : 2 : 0 : * 8
)");
  for (int s = 0; s < 3; ++s) {
    for (int next = 0; next < 3; ++next) {
      const double ta = s == 1 ? (next == 0 ? 0.0 : 0.5) : (s == next ? 1.0 : 0.0);
      const double tb = s == 2 ? (next == 0 ? 0.0 : next == 1 ? 0.25 : 0.75) : (next == 0);
      EXPECT_DOUBLE_EQ(m.transition_probability(s, 0, next), ta) << s << next;
      EXPECT_DOUBLE_EQ(m.transition_probability(s, 1, next), tb) << s << next;
      for (int o = 0; o < 2; ++o) {
        double ra = 1.0;
        if (s == 0 && next == 1) ra = o == 0 ? -3.0 : -4.0;
        if (s == 1) ra = 10.0 * next + o;
        double rb = o == 1 ? 5.0 : 1.0;
        if (s == 2 && next == 0) rb = 8.0;
        EXPECT_DOUBLE_EQ(m.reward(s, 0, next, o), ra) << s << next << o;
        EXPECT_DOUBLE_EQ(m.reward(s, 1, next, o), rb) << s << next << o;
      }
    }
  }
  EXPECT_DOUBLE_EQ(m.observation_probability(0, 2, 0), 0.9);
  EXPECT_DOUBLE_EQ(m.observation_probability(1, 2, 0), 0.5);
  EXPECT_DOUBLE_EQ(m.observation_probability(0, 0, 1), 0.5);
}

TEST(PomdpReader, LaterMatricesOverrideEarlierRows) {
  const FlatPomdp m = parse(std::string(kHeader3) + R"(
T: a : 0 0 1 0
T: a uniform            # overrides the row above
T: b : 0 0 1 0
T: b : 0 : 2 1          # a cell within the row: 0 1 1 -> sums to 2
T: b : 0 : 1 0
T: b : 1 uniform
T: b : 2 reset
O: a
1 0
0.5 0.5
0 1
O: b uniform
)");
  for (int next = 0; next < 3; ++next) {
    EXPECT_NEAR(m.transition_probability(0, 0, next), 1.0 / 3.0, 1e-15);
    EXPECT_NEAR(m.transition_probability(1, 1, next), 1.0 / 3.0, 1e-15);
    EXPECT_NEAR(m.transition_probability(2, 1, next), 1.0 / 3.0, 1e-15);  // reset: start
  }
  EXPECT_DOUBLE_EQ(m.transition_probability(0, 1, 2), 1.0);
  EXPECT_TRUE(m.is_reset(2, 1));
  EXPECT_DOUBLE_EQ(m.observation_probability(0, 1, 1), 0.5);
  EXPECT_DOUBLE_EQ(m.observation_probability(0, 2, 1), 1.0);
  EXPECT_DOUBLE_EQ(m.observation_probability(1, 2, 1), 0.5);
  // Nothing specified for R: every reward is 0.
  EXPECT_DOUBLE_EQ(m.reward(1, 1, 2, 1), 0.0);
}

std::string minimal_body() { return "T: * identity\nO: * uniform\n"; }

TEST(PomdpReader, StartVariants) {
  const std::string header = "discount: 0.9\nstates: s0 s1 s2 s3\nactions: 1\nobservations: 1\n";
  const auto expect_start = [&](const std::string& start, const std::vector<double>& b0) {
    const FlatPomdp m = parse(header + start + "\n" + minimal_body());
    for (int s = 0; s < 4; ++s) {
      EXPECT_NEAR(m.start_probability(s), b0[static_cast<std::size_t>(s)], 1e-15)
          << "'" << start << "', state " << s;
    }
  };
  const std::vector<double> uniform{0.25, 0.25, 0.25, 0.25};
  expect_start("", uniform);
  expect_start("start: uniform", uniform);
  expect_start("start: 0.1 0.2 0.3 0.4", {0.1, 0.2, 0.3, 0.4});
  expect_start("start: s2", {0, 0, 1, 0});
  expect_start("start include: s1 3", {0, 0.5, 0, 0.5});
  expect_start("start exclude: 0", {0, 1.0 / 3, 1.0 / 3, 1.0 / 3});
  expect_start("start: 2", {0, 0, 1, 0});  // a lone index, as MDP files write it
  expect_start("start: 1 0 0 0", {1, 0, 0, 0});
  expect_parse_error(header + "start: 4\n", 5, "start state 4 is out of range");
  expect_parse_error(header + "start: 1 0 0\n" + minimal_body(), 5, "needs 4 values, found 3");
  // `start` may come after the entries as well.
  const FlatPomdp late = parse(header + minimal_body() + "start: s3\n");
  EXPECT_DOUBLE_EQ(late.start_probability(3), 1.0);
  fbrl::bn::Rng rng(fbrl::testing::seed(5));
  EXPECT_EQ(late.sample_start(rng), 3);
}

TEST(PomdpReader, NamesAndIndices) {
  // Counts: the names are the indices.
  const FlatPomdp counted = parse(
      "discount: 0.5 states: 2 actions: 2 observations: 3\n"
      "T: 0 identity T: 1 : 0 : 1 1 T: 1 : 1 : 0 1 O: * : * : 2 1\n"
      "R: 1 : 0 : 1 : 2 7");
  EXPECT_EQ(counted.state_name(1), "1");
  EXPECT_DOUBLE_EQ(counted.transition_probability(0, 1, 1), 1.0);
  EXPECT_DOUBLE_EQ(counted.reward(0, 1, 1, 2), 7.0);
  // Names: an entry may use either.
  const FlatPomdp named = parse(
      "observations: hear-left hear-right\n"
      "actions: stay\n"
      "states: left right\n"
      "discount: 1\n"
      "T: stay : left : 1 1\n"
      "T: 0 : 1 : left 1\n"
      "O: stay : * : hear-left 0.7\n"
      "O: 0 : * : 1 0.3\n");
  EXPECT_DOUBLE_EQ(named.transition_probability(0, 0, 1), 1.0);
  EXPECT_DOUBLE_EQ(named.transition_probability(1, 0, 0), 1.0);
  EXPECT_DOUBLE_EQ(named.observation_probability(0, 1, 1), 0.3);
  EXPECT_EQ(named.observation_name(1), "hear-right");
  EXPECT_DOUBLE_EQ(named.discount(), 1.0);
}

TEST(PomdpReader, NumbersCommentsAndLayout) {
  // Integers, "1.", exponents, comments, CRLF line ends, everything on few lines.
  const FlatPomdp m = parse(
      "discount: 9.5e-1 # comment\r\nstates: 2 actions: 1 observations: 2\r\n"
      "T: 0 1. 0 25E-2 0.75\r\nO: 0 : * 1 0 # trailing\r\nR: 0 : * : * : * +2.5e0\r\n"
      "R: 0 : 1 : 1 : 1 -1e-400\n");
  EXPECT_DOUBLE_EQ(m.discount(), 0.95);
  EXPECT_DOUBLE_EQ(m.transition_probability(1, 0, 1), 0.75);
  EXPECT_DOUBLE_EQ(m.reward(0, 0, 0, 0), 2.5);
  EXPECT_DOUBLE_EQ(m.reward(1, 0, 1, 1), 0.0);  // underflows to (minus) zero
}

TEST(PomdpReader, CostsAndRealWorldSpellings) {
  const std::string body =
      "states: 1 actions: 1 observations: 1 T: * identity O: * uniform "
      "R: * : * : * : * 4\n";
  EXPECT_DOUBLE_EQ(parse("discount: 0.9 values: cost " + body).reward(0, 0, 0, 0), -4.0);
  EXPECT_DOUBLE_EQ(parse("discount: 0.9 values: costs " + body).reward(0, 0, 0, 0), -4.0);
  EXPECT_DOUBLE_EQ(parse("discount: 0.9 values: rewards " + body).reward(0, 0, 0, 0), 4.0);
  EXPECT_DOUBLE_EQ(parse("discount: 0.9 values: reward " + body).reward(0, 0, 0, 0), 4.0);
}

TEST(PomdpReader, MissingDiscountNeedsTheCallersValue) {
  const std::string text = "states: 1 actions: 1 observations: 1 T: * identity O: * uniform\n";
  expect_parse_error(text, 0, "no 'discount:' line");
  PomdpReadOptions options;
  options.discount = 0.8;
  EXPECT_DOUBLE_EQ(parse(text, options).discount(), 0.8);
  // The file's own discount wins unless told otherwise.
  EXPECT_DOUBLE_EQ(parse("discount: 0.5 " + text, options).discount(), 0.5);
  options.discount_overrides_file = true;
  EXPECT_DOUBLE_EQ(parse("discount: 0.5 " + text, options).discount(), 0.8);
  options.discount = 2.0;
  expect_parse_error(text, 0, "not in [0, 1]", options);
}

// --- errors ----------------------------------------------------------------------------------

const std::string kTigerHeader =
    "discount: 0.95\n"                         // 1
    "states: tiger-left tiger-right\n"         // 2
    "actions: listen open-left open-right\n"   // 3
    "observations: tiger-left tiger-right\n";  // 4
const std::string kTigerRest = "T: open-left uniform\nT: open-right uniform\nO: * uniform\n";

TEST(PomdpReaderErrors, MissingNumbers) {
  expect_parse_error(kTigerHeader + "T: listen : tiger-left : tiger-left\n\nO: * uniform\n", 5,
                     "expected a probability for 'T: listen : tiger-left : tiger-left', found "
                     "the reserved word 'O'");
  expect_parse_error(kTigerHeader + "R: listen : * : * : *\n", 5, "expected a value");
  expect_parse_error("discount:\nstates: 2\n", 2, "expected a number after 'discount:'");
  expect_parse_error(kTigerHeader + "R: listen : * : * : * -\n", 6,
                     "expected a number after the sign");
}

TEST(PomdpReaderErrors, BadNames) {
  expect_parse_error(kTigerHeader + "T: jump identity\n", 5, "unknown action 'jump' in 'T:'");
  expect_parse_error(kTigerHeader + "T: listen : tiger-middle identity\n", 5,
                     "unknown state 'tiger-middle'");
  expect_parse_error(kTigerHeader + "O: listen : tiger-left : roar 1\n", 5,
                     "unknown observation 'roar'");
  expect_parse_error(kTigerHeader + "T: 3 identity\n", 5, "action 3 in 'T:' is out of range");
  expect_parse_error(kTigerHeader + "start: nowhere\n", 5, "unknown state 'nowhere'");
  expect_parse_error("states: a b a\n", 1, "duplicate state name 'a'");
  expect_parse_error("states: 2\nactions: 1\nobservations: 1\nT: 0 : s0 identity\n", 4,
                     "the states are numbered 0..1");
}

TEST(PomdpReaderErrors, RowsNotSummingToOne) {
  expect_parse_error(
      kTigerHeader + "T: listen identity\n" + kTigerRest + "\nT: listen : tiger-right\n0.5 0.4\n",
      10, "T: action 'listen', state 'tiger-right': the probabilities sum to 0.9");
  expect_parse_error(kTigerHeader +
                         "T: * uniform\nO: * uniform\nO: open-left : tiger-left : "
                         "tiger-right 0.75\n",
                     7, "O: action 'open-left', state 'tiger-left': the probabilities sum to 1.25");
  // A row nobody mentions sums to zero; no line is to blame.
  expect_parse_error(kTigerHeader + "T: listen identity\nT: open-left uniform\nO: * uniform\n", 0,
                     "T: action 'open-right', state 'tiger-left': no probabilities are given");
  expect_parse_error(kTigerHeader + "start: 0.5 0.6\n" + kTigerRest, 5,
                     "the start probabilities sum to 1.1");
  expect_parse_error(kTigerHeader + "start exclude: 0 1\n" + kTigerRest, 5, "excludes every state");
}

TEST(PomdpReaderErrors, UnknownOrMisplacedReservedWords) {
  expect_parse_error("discount: 0.9\ndiscout: 0.95\n", 2, "unknown keyword 'discout'");
  expect_parse_error(kTigerHeader + "O: listen identity\n", 5,
                     "the reserved word 'identity' is not allowed in an O matrix");
  expect_parse_error(kTigerHeader + "T: listen : tiger-left identity\n", 5,
                     "'identity' is a whole matrix");
  expect_parse_error(kTigerHeader + "T: listen reset\n", 5, "'reset' applies to a row");
  expect_parse_error(kTigerHeader + "R: listen : * uniform\n", 5,
                     "the reserved word 'uniform' is not allowed in R entries");
  expect_parse_error(kTigerHeader + "uniform\n", 5, "the reserved word 'uniform' cannot start");
  expect_parse_error(kTigerHeader + "E: listen\n", 5, "unknown keyword 'E'");
  expect_parse_error("values: profit\n", 1, "expected 'reward' or 'cost'");
  // A name list ends at a reserved word; a misspelt keyword after it is still caught.
  expect_parse_error("states: a b\nactoins: x y\n", 2, "unknown keyword 'actoins'");
  expect_parse_error("states: a b\nstart include: a\nactoins: x\n", 3, "unknown keyword");
}

TEST(PomdpReaderErrors, TruncatedOrOverlongMatrices) {
  // The matrix stops at line 8 (3 of 4 values); the error points there.
  expect_parse_error(
      kTigerHeader + "T: * uniform\nO: listen\n0.85 0.15\n0.15\n" + "O: open-left uniform\n", 8,
      "truncated: the matrix 'O: listen' (2 x 2 probabilities) needs 4 values, "
      "found 3");
  expect_parse_error(kTigerHeader + "T: listen\n1 0\n0\n", 7,
                     "needs 4 values, found 3 before "
                     "the end of the file");
  expect_parse_error(kTigerHeader + "T: listen : tiger-left 1 0 0\n", 5,
                     "too many values for the row 'T: listen : tiger-left'");
  expect_parse_error(kTigerHeader + "R: listen : tiger-left : * 1 2\n3\n", 6, "too many values");
}

TEST(PomdpReaderErrors, LexicalErrors) {
  expect_parse_error("discount: .95\n", 1, "a number needs a digit before its decimal point");
  expect_parse_error("discount: 0.9\nstates = 2\n", 2, "unexpected character '='");
  expect_parse_error("discount: 0.9\n\nstates: 2abc\n", 3, "malformed number '2abc'");
  expect_parse_error("discount: 1e999\n", 1, "out of range");
  expect_parse_error("discount: 0.9\nstates: 2\x01\n", 2, "unexpected character '\\x01'");
  expect_parse_error(kTigerHeader + "T: listen : tiger-left : tiger-left -1\n", 5,
                     "a probability cannot have a sign");
}

TEST(PomdpReaderErrors, StructureErrors) {
  expect_parse_error("discount: 0.9\nstates: 2\nactions: 2\nT: 0 identity\n", 4,
                     "'T:' entry before 'observations:' is declared");
  expect_parse_error("discount: 0.9\nstates: 2\nactions: 2\n", 0,
                     "the file has no 'observations:' declaration");
  expect_parse_error("discount: 0.9\ndiscount: 0.8\n", 2,
                     "duplicate 'discount:' (first given at "
                     "line 1)");
  expect_parse_error("states: 2\nstates: 3\n", 2, "duplicate 'states:'");
  expect_parse_error(kTigerHeader + kTigerRest + "discount: 0.5\n", 8,
                     "must come before the T, O and R entries");
  expect_parse_error("start: uniform\n", 1, "'start' needs 'states:' declared before it");
  expect_parse_error("states: 0\n", 1, "needs at least one state");
  expect_parse_error("discount: 1.5\n", 1, "the discount must be in [0, 1]");
  expect_parse_error(kTigerHeader + "R: listen 1\n", 5, "an R entry is 'R: action : state");
  expect_parse_error(kTigerHeader + "T listen identity\n", 5, "expected ':' after 'T'");
  expect_parse_error(kTigerHeader + "T: listen : * :\n", 6, "for the state in 'T: listen : *'");
  expect_parse_error("discount: 0.9 0.8\n", 1, "expected a declaration or an entry");
}

TEST(PomdpReaderErrors, SizeLimits) {
  PomdpReadOptions small;
  small.max_entries = 1000;
  expect_parse_error("states: 100000000000000000000\n", 1, "exceeds the size limit");
  expect_parse_error("states: 5000\n", 1, "exceeds the size limit", small);
  expect_parse_error("discount: 0.5 states: 100\nactions: 100\nobservations: 1\nT: * uniform\n", 4,
                     "exceed the size limit", small);
  expect_parse_error(
      "discount: 0.5 states: 30\nactions: 2\nobservations: 1\nT: * uniform\n"
      "O: * uniform\n",
      4, "stored entries (the size limit)", small);
  // Refused at the first entry, before the rows are allocated: 600 T rows and 600 O rows need
  // 1200 entries at least.
  expect_parse_error("discount: 0.5 states: 600\nactions: 1\nobservations: 1\nT: * identity\n", 4,
                     "need at least 1200 stored entries and exceed the size limit of 1000", small);
}

TEST(PomdpReaderErrors, ZeroDiscountRefusedAtItsLineWhenAsked) {
  PomdpReadOptions positive;
  positive.require_positive_discount = true;
  expect_parse_error("states: 2\ndiscount: 0\n", 2, "must be in (0, 1]", positive);
}

}  // namespace
