// BIF, CSV and parent-list readers and writers: quirks, round trips and typed errors.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "fbrl/bn/bn.hpp"
#include "fbrl_test.hpp"

#ifndef FBRL_BN_TEST_DATA_DIR
#error "FBRL_BN_TEST_DATA_DIR must name tests/bn/data"
#endif

namespace fbrl::bn {
namespace {

// The line a ParseError reports, or -1 when `fn` does not throw one.
template <class Fn>
int parse_error_line(Fn&& fn) {
  try {
    fn();
  } catch (const ParseError& e) {
    return e.line();
  }
  return -1;
}

const char* kQuirky = R"(// a comment
/* a block
   comment */
network "quirky net" {
  property "a ; property { with } punctuation" ;
}
variable age {
  type discrete[3] { 0-3_days, 12+, 5-12 };
  property weight 1 ;
}
variable Sex { type discrete [ 2 ] { 0, 1_1 }; }
variable lvl {
  type discrete [ 2 ] { 10_MG_L, high };
}
probability ( age ) {
  table 0.2 0.3 0.5 ;
}
probability ( Sex ) { table 0.6, 0.4; }
probability ( lvl | Sex, age ) {   // parents in a different order than declared
  default 0.5, 0.5;
  (1_1, 12+) 0.9, 0.1;
  (0, 0-3_days) 0.25, 0.75;
}
)";

TEST(Bif, ReadsRealWorldQuirks) {
  const BayesNet net = parse_bif(kQuirky, "quirky.bif");
  EXPECT_EQ(net.name, "quirky net");
  ASSERT_EQ(net.space.num_variables(), 3);
  EXPECT_EQ(net.space.variable(0).states[0], "0-3_days");
  EXPECT_EQ(net.space.variable(0).states[1], "12+");
  EXPECT_EQ(net.space.variable(2).states[0], "10_MG_L");
  const auto& s = net.network.structure();
  const std::vector<int> pa{0, 1};  // sorted: age (0), Sex (1)
  ASSERT_TRUE(std::ranges::equal(s.parents(2), pa));
  // Configuration = age * 2 + Sex.
  const CountTable& t = net.network.table(2);
  EXPECT_DOUBLE_EQ(t.expected(1 * 2 + 1, 0), 0.9);  // age 12+, Sex 1_1
  EXPECT_DOUBLE_EQ(t.expected(0 * 2 + 0, 1), 0.75);
  EXPECT_DOUBLE_EQ(t.expected(2 * 2 + 0, 0), 0.5);  // default
  EXPECT_DOUBLE_EQ(net.network.table(0).expected(0, 2), 0.5);
  net.network.validate_probabilities();
}

TEST(Bif, TableWithParentsHasChildSlowest) {
  const char* text = R"(network n { }
variable a { type discrete [ 2 ] { x, y }; }
variable b { type discrete [ 3 ] { p, q, r }; }
probability ( a ) { table 0.5 0.5; }
probability ( b | a ) { table 0.1 0.2  0.3 0.4  0.6 0.4; }
)";
  const BayesNet net = parse_bif(text);
  const CountTable& t = net.network.table(1);
  EXPECT_DOUBLE_EQ(t.count(0, 0), 0.1);  // a = x, b = p
  EXPECT_DOUBLE_EQ(t.count(1, 0), 0.2);  // a = y, b = p
  EXPECT_DOUBLE_EQ(t.count(0, 1), 0.3);
  EXPECT_DOUBLE_EQ(t.count(1, 2), 0.4);
}

TEST(Bif, AsiaFileRoundTrip) {
  const BayesNet net = read_bif(std::string(FBRL_BN_TEST_DATA_DIR) + "/asia.bif");
  ASSERT_EQ(net.space.num_variables(), 8);
  const int dysp = net.space.index_of("dysp");
  const int either = net.space.index_of("either");
  const int bronc = net.space.index_of("bronc");
  const std::vector<int> pa{bronc, either};
  ASSERT_TRUE(std::ranges::equal(net.network.structure().parents(dysp), pa));
  EXPECT_DOUBLE_EQ(net.network.table(dysp).expected(1 * 2 + 0, 0), 0.7);  // bronc no, either yes
  const BayesNet back = parse_bif(to_bif(net), "written");
  EXPECT_EQ(back.space, net.space);
  EXPECT_EQ(back.network, net.network);
  EXPECT_EQ(back.name, net.name);
}

TEST(Bif, RandomNetworksRoundTripExactly) {
  Rng rng(fbrl::testing::seed(51));
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 2 + static_cast<int>(rng.below(5));
    std::vector<Variable> vars;
    std::vector<int> cards;
    for (int i = 0; i < n; ++i) {
      Variable v;
      v.name = std::string("v_\u00e9");  // non-ASCII (UTF-8) names survive
      v.name.append(std::to_string(i));
      v.cardinality = 1 + static_cast<int>(rng.below(3));
      for (int k = 0; k < v.cardinality; ++k) {
        std::string state = std::to_string(k);
        state.append("-s+");
        v.states.push_back(state);
      }
      cards.push_back(v.cardinality);
      vars.push_back(v);
    }
    TwoSliceStructure s({}, cards);
    for (int c = 1; c < n; ++c) {  // parents among earlier variables: acyclic
      std::vector<int> ps;
      for (int p = 0; p < c; ++p) {
        if (rng.below(2)) ps.push_back(p);
      }
      s.set_parents(c, ps);
    }
    BayesNet net{"random", FactoredSpace(vars), Network(s, 1.0)};
    CountTable draw;
    for (int c = 0; c < n; ++c) {
      net.network.table(c).sample_dirichlet(rng, draw);
      net.network.table(c) = draw;
    }
    const BayesNet back = parse_bif(to_bif(net));
    ASSERT_EQ(back.network, net.network);
    ASSERT_EQ(back.space, net.space);
  }
}

TEST(Bif, ErrorsNameTheLine) {
  EXPECT_EQ(parse_error_line([] {
              (void)parse_bif("network n {\n}\nvariable a {\n  type discrete [ 2 ] { x y }\n}\n");
            }),
            5);  // missing ';' after the states
  EXPECT_EQ(parse_error_line([] {
              (void)parse_bif(
                  "variable a { type discrete [ 2 ] { x, y }; }\n"
                  "probability ( a ) {\n  table 0.5 0.6;\n}\n");
            }),
            2);  // row does not sum to 1
  EXPECT_EQ(parse_error_line([] {
              (void)parse_bif(
                  "variable a { type discrete [ 2 ] { x, y }; }\n"
                  "probability ( a | b ) { table 0.5 0.5; }\n");
            }),
            2);  // unknown parent
  EXPECT_EQ(parse_error_line([] {
              (void)parse_bif(
                  "variable a { type discrete [ 2 ] { x, y }; }\n"
                  "variable b { type discrete [ 2 ] { x, y }; }\n"
                  "probability ( a | b ) { (x) 0.5 0.5; (y) 0.5 0.5; }\n"
                  "probability ( b | a ) { (x) 0.5 0.5; (y) 0.5 0.5; }\n");
            }),
            4);  // cycle
  EXPECT_EQ(parse_error_line([] {
              (void)parse_bif(
                  "variable a { type discrete [ 2 ] { x, y }; }\n"
                  "variable b { type discrete [ 2 ] { x, y }; }\n"
                  "probability ( a ) { table 0.5 0.5; }\n"
                  "probability ( b | a ) {\n (x) 0.5 0.5;\n (z) 0.5 0.5; }\n");
            }),
            6);  // unknown parent state
  EXPECT_EQ(parse_error_line([] {
              (void)parse_bif(
                  "variable a { type discrete [ 2 ] { x, y }; }\n"
                  "variable b { type discrete [ 2 ] { x, y }; }\n"
                  "probability ( a ) { table 0.5 0.5; }\n"
                  "probability ( b | a ) {\n (x) 0.5 0.5; }\n");
            }),
            4);  // missing row, no default
  EXPECT_EQ(
      parse_error_line([] { (void)parse_bif("variable a { type discrete [ 2 ] { x, y }; }\n"); }),
      1);  // no probability block
  EXPECT_EQ(parse_error_line([] { (void)parse_bif("/* never closed\n\n"); }), 1);
  EXPECT_GE(parse_error_line([] { (void)parse_bif(""); }), 0);
  EXPECT_THROW((void)read_bif("/nonexistent/file.bif"), InvalidArgument);
}

TEST(Bif, WriterQuotesOddNamesAndRejectsUnwritableOnes) {
  BayesNet net{"my net", FactoredSpace({Variable{"has space", 2, {"a,b", "c//d"}}}),
               Network(TwoSliceStructure({}, {2}), 0.5)};
  const BayesNet back = parse_bif(to_bif(net));
  EXPECT_EQ(back.name, "my net");
  EXPECT_EQ(back.space, net.space);
  EXPECT_EQ(back.network, net.network);
  net.space = FactoredSpace({Variable{"quote\"d", 2, {}}});
  EXPECT_THROW((void)to_bif(net), InvalidArgument);
  const BayesNet quirky = parse_bif(kQuirky);
  EXPECT_EQ(parse_bif(to_bif(quirky)).network, quirky.network);
}

TEST(Csv, InfersVariablesFromNamesAndIntegers) {
  const Dataset d = parse_csv("a, b ,c\r\nyes,2,\"x,y\"\n\nno,0,z\nyes,1,\"x,y\"\n");
  ASSERT_EQ(d.num_columns(), 3);
  ASSERT_EQ(d.num_rows(), 3);
  EXPECT_EQ(d.space.variable(1).name, "b");
  EXPECT_EQ(d.space.variable(0).states, (std::vector<std::string>{"yes", "no"}));
  EXPECT_TRUE(d.space.variable(1).states.empty());
  EXPECT_EQ(d.space.cardinality(1), 3);
  EXPECT_EQ(d.space.variable(2).states[0], "x,y");
  EXPECT_EQ(d.row(1)[0], 1);
  EXPECT_EQ(d.row(0)[1], 2);
  std::ostringstream os;
  write_csv(os, d);
  const Dataset back = parse_csv(os.str(), "back", &d.space);
  EXPECT_EQ(back.values, d.values);
}

TEST(Csv, SchemaReordersColumnsAndChecksStates) {
  const FactoredSpace schema({Variable{"x", 2, {"lo", "hi"}}, Variable{"y", 3, {}}});
  const Dataset d = parse_csv("y,x\n2,hi\n0,lo\n1,1\n", "s.csv", &schema);
  ASSERT_EQ(d.num_rows(), 3);
  EXPECT_EQ(d.row(0)[0], 1);
  EXPECT_EQ(d.row(0)[1], 2);
  EXPECT_EQ(d.row(2)[0], 1);  // integer index of a named state
  EXPECT_EQ(parse_error_line([&] { (void)parse_csv("y,x\n2,hi\n0,medium\n", "s", &schema); }), 3);
  EXPECT_EQ(parse_error_line([&] { (void)parse_csv("y,x\n3,hi\n", "s", &schema); }), 2);
  EXPECT_EQ(parse_error_line([&] { (void)parse_csv("y,z\n", "s", &schema); }), 1);
  EXPECT_EQ(parse_error_line([&] { (void)parse_csv("y\n1\n", "s", &schema); }), 1);
}

TEST(Csv, ByteOrderMarkAndOddNamesRoundTrip) {
  // A leading byte-order mark is skipped; a name that itself starts with one is written quoted.
  const Dataset d = parse_csv("\xEF\xBB\xBF\xEF\xBB\xBFx, y\n\" a \",\"q\"\"\"\n");
  ASSERT_EQ(d.num_columns(), 2);
  EXPECT_EQ(d.space.variable(0).name, "\xEF\xBB\xBFx");
  EXPECT_EQ(d.space.variable(0).states[0], " a ");
  EXPECT_EQ(d.space.variable(1).states[0], "q\"");
  std::ostringstream os;
  write_csv(os, d);
  const Dataset back = parse_csv(os.str(), "back", &d.space);
  EXPECT_EQ(back.space, d.space);
  EXPECT_EQ(back.values, d.values);
}

TEST(Csv, ErrorsNameTheLine) {
  EXPECT_EQ(parse_error_line([] { (void)parse_csv("a,b\n1,2\n1,2,3\n"); }), 3);
  EXPECT_EQ(parse_error_line([] { (void)parse_csv("a,b\n1,\n"); }), 2);
  EXPECT_EQ(parse_error_line([] { (void)parse_csv("a,a\n1,2\n"); }), 1);
  EXPECT_EQ(parse_error_line([] { (void)parse_csv("a,b\n\"open,2\n"); }), 2);
  EXPECT_GE(parse_error_line([] { (void)parse_csv(""); }), 1);
  EXPECT_GE(parse_error_line([] { (void)parse_csv("\n \n"); }), 1);
}

TEST(ParentList, ParsesAndRoundTrips) {
  const auto space = FactoredSpace::from_cardinalities(std::vector<int>{2, 2, 3}, "v");
  const auto s =
      parse_parent_list("# header\nv2: v0, v1\n\nv1: v0   # trailing comment\nv0:\n", space);
  const std::vector<int> pa{0, 1};
  EXPECT_TRUE(std::ranges::equal(s.parents(2), pa));
  EXPECT_EQ(s.parents(1).size(), 1u);
  EXPECT_EQ(parse_parent_list(to_parent_list(s, space), space), s);
}

TEST(ParentList, ErrorsNameTheLine) {
  const auto space = FactoredSpace::from_cardinalities(std::vector<int>{2, 2, 3}, "v");
  EXPECT_EQ(parse_error_line([&] { (void)parse_parent_list("v0: v1\nv1: v9\n", space); }), 2);
  EXPECT_EQ(parse_error_line([&] { (void)parse_parent_list("v0: v1\nv1: v2\nv2: v0\n", space); }),
            3);
  EXPECT_EQ(parse_error_line([&] { (void)parse_parent_list("v0 v1\n", space); }), 1);
  EXPECT_EQ(parse_error_line([&] { (void)parse_parent_list("v0: v1\nv0: v2\n", space); }), 2);
  EXPECT_EQ(parse_error_line([&] { (void)parse_parent_list("v0: v0\n", space); }), 1);
  EXPECT_EQ(parse_error_line([&] { (void)parse_parent_list(": v0\n", space); }), 1);
}

}  // namespace
}  // namespace fbrl::bn
