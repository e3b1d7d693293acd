// Command-line tests of `fbrl bn score|sample|mcmc`: outputs checked against the library, structure
// MCMC against the exact posterior over the 25 DAGs on 3 variables, and bad input -> exit code 2
// with a one-line error.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "bn_cli_test_support.hpp"
#include "fbrl/bn/bn.hpp"
#include "fbrl_test.hpp"

namespace fbrl::bn {
namespace {

namespace fs = std::filesystem;

using namespace cli_test;

std::string asia() { return std::string(FBRL_BN_TEST_DATA_DIR) + "/asia.bif"; }

TEST(BnCli, SampleIsDeterministicPerSeed) {
  const CliRun a = run("bn sample --network '" + asia() + "' --rows 50 --seed 5");
  const CliRun b = run("bn sample --network '" + asia() + "' --rows 50 --seed 5");
  const CliRun c = run("bn sample --network '" + asia() + "' --rows 50 --seed 6");
  ASSERT_EQ(a.exit_code, 0) << a.err;
  EXPECT_EQ(a.out, b.out);
  EXPECT_NE(a.out, c.out);
  const BayesNet net = read_bif(asia());
  const Dataset d = parse_csv(a.out, "stdout", &net.space);
  EXPECT_EQ(d.num_rows(), 50);
}

TEST(BnCli, ScoreJsonMatchesLibrary) {
  const CliRun s = run("bn sample --network '" + asia() + "' --rows 300 --seed 9");
  ASSERT_EQ(s.exit_code, 0) << s.err;
  const auto data_path = write_file("asia.csv", s.out);
  const auto structure = write_file("asia.txt",
                                    "# the Asia structure\ntub: asia\nlung: smoke\nbronc: smoke\n"
                                    "either: tub, lung\nxray: either\ndysp: bronc either\n");
  const CliRun r = run("bn score --data '" + data_path.string() + "' --structure '" +
                       structure.string() + "' --score bdeu --ess 2 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const Dataset data = read_csv(data_path.string());
  const TwoSliceStructure st = read_parent_list(structure.string(), data.space);
  BDScore score(data, PriorCounts::bdeu(2.0));
  EXPECT_NEAR(j["score"].get<double>(), score.total(st), 1e-9);
  double sum = 0.0;
  for (const auto& [name, value] : j["families"].items()) {
    const int c = data.space.index_of(name);
    EXPECT_NEAR(value.get<double>(), score.family(c, st.parents(c)), 1e-9) << name;
    sum += value.get<double>();
  }
  EXPECT_NEAR(sum, j["score"].get<double>(), 1e-9);
  // The BIF structure gives the same total (same graph; states matched by name).
  const CliRun b = run("bn score --data '" + data_path.string() + "' --structure '" + asia() +
                       "' --score bdeu --ess 2 --json");
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const BayesNet net = read_bif(asia());
  const Dataset schema_data = read_csv(data_path.string(), &net.space);
  BDScore score2(schema_data, PriorCounts::bdeu(2.0));
  EXPECT_NEAR(nlohmann::json::parse(b.out)["score"].get<double>(),
              score2.total(net.network.structure()), 1e-9);
  // BDe with the BIF as prior network, and K2, run and print finite scores.
  for (const char* kind : {"bde", "k2"}) {
    const CliRun k = run("bn score --data '" + data_path.string() + "' --structure '" + asia() +
                         "' --score " + kind + " --ess 10 --json");
    ASSERT_EQ(k.exit_code, 0) << k.err;
    EXPECT_TRUE(nlohmann::json::parse(k.out)["score"].is_number());
  }
}

TEST(BnCli, McmcOnThreeVariablesMatchesExactPosterior) {
  // Data from 0 -> 1 -> 2 (noisy copies), 30 rows, written by the test.
  Rng rng(fbrl::testing::seed(61));
  TwoSliceStructure truth({}, {2, 2, 2});
  truth.set_parents(1, {0});
  truth.set_parents(2, {1});
  Network net(truth);
  std::vector<double> half{0.5, 0.5}, keep0{0.8, 0.2}, keep1{0.25, 0.75};
  net.table(0).set_row(0, half);
  for (int j = 1; j < 3; ++j) {
    net.table(j).set_row(0, keep0);
    net.table(j).set_row(1, keep1);
  }
  Dataset data(FactoredSpace({Variable{"A", 2, {}}, Variable{"B", 2, {}}, Variable{"C", 2, {}}}));
  std::vector<int> v(3);
  for (int i = 0; i < 30; ++i) {
    net.sample_outputs(v, rng);
    data.add_row(v);
  }
  std::ostringstream csv;
  write_csv(csv, data);
  const auto path = write_file("abc.csv", csv.str());
  BDScore score(data, PriorCounts::bdeu(1.0));
  StructurePrior prior(0, 3);
  std::int64_t count = 0;
  const auto exact = exact_edge_posterior(score, prior, TwoSliceStructure({}, {2, 2, 2}), &count);
  ASSERT_EQ(count, 25);
  // 8 independent chains (seeds 1..8). Their spread gives the standard error of the mean edge
  // frequency; require |mean - exact| <= 5 SE + 0.005 and SE < 0.02 (a non-mixing chain fails).
  const int chains = 8;
  std::vector<std::vector<double>> freq(chains, std::vector<double>(9, 0.0));
  for (int k = 0; k < chains; ++k) {
    const CliRun r = run("bn mcmc --data '" + path.string() +
                         "' --score bdeu --ess 1 --iterations 6000 --burn-in 500 --seed " +
                         std::to_string(k + 1) + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    for (const auto& e : j["edges"]) {
      const int from = data.space.index_of(e["from"].get<std::string>());
      const int to = data.space.index_of(e["to"].get<std::string>());
      freq[k][from * 3 + to] = e["probability"].get<double>();
    }
  }
  for (int from = 0; from < 3; ++from) {
    for (int to = 0; to < 3; ++to) {
      if (from == to) continue;
      double mean = 0.0, sq = 0.0;
      for (const auto& f : freq) mean += f[from * 3 + to] / chains;
      for (const auto& f : freq) sq += (f[from * 3 + to] - mean) * (f[from * 3 + to] - mean);
      const double se = std::sqrt(sq / (chains - 1) / chains);
      const double p = exact[static_cast<std::size_t>(from) * 3 + to];
      EXPECT_LT(se, 0.02);
      EXPECT_NEAR(mean, p, 5 * se + 0.005) << from << " -> " << to;
    }
  }
}

TEST(BnCli, McmcTextOutputAndMaxParents) {
  const CliRun s = run("bn sample --network '" + asia() + "' --rows 200 --seed 2");
  ASSERT_EQ(s.exit_code, 0);
  const auto data_path = write_file("asia.csv", s.out);
  const CliRun r =
      run("bn mcmc --data '" + data_path.string() +
          "' --score k2 --iterations 2000 --burn-in 100 --seed 4 --max-parents 1 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const auto& [name, parents] : j["best"]["parents"].items()) EXPECT_LE(parents.size(), 1u);
  const CliRun t =
      run("bn mcmc --data '" + data_path.string() + "' --iterations 500 --burn-in 50 --seed 4");
  ASSERT_EQ(t.exit_code, 0) << t.err;
  EXPECT_NE(t.out.find("# best structure found"), std::string::npos);
}

TEST(BnCli, BadInputGivesOneLineAndExitCode2) {
  const auto data = write_file("d.csv", "A,B,C\n0,1,0\n1,1,0\n");
  const auto d = data.string();
  expect_one_line_error("bn score --data /nonexistent/d.csv --structure '" + asia() + "'",
                        "cannot open file");
  const auto unknown = write_file("unknown.txt", "A: B\nC: Z\n");
  expect_one_line_error("bn score --data '" + d + "' --structure '" + unknown.string() + "'",
                        "unknown variable 'Z'");
  const auto cyclic = write_file("cyclic.txt", "A: B\nB: C\nC: A\n");
  expect_one_line_error("bn score --data '" + d + "' --structure '" + cyclic.string() + "'",
                        "cycle");
  const auto wide = write_file("wide.csv", "A,B,C\n0,1,0\n1,1\n");
  const auto ok_structure = write_file("ok.txt", "B: A\n");
  expect_one_line_error(
      "bn score --data '" + wide.string() + "' --structure '" + ok_structure.string() + "'",
      "wide.csv:3:");
  const auto bad_state = write_file("bad_state.csv",
                                    "asia,tub,smoke,lung,bronc,either,xray,dysp\n"
                                    "yes,no,maybe,no,no,no,no,no\n");
  expect_one_line_error("bn score --data '" + bad_state.string() + "' --structure '" + asia() + "'",
                        "'maybe' is not a state of variable 'smoke'");
  const auto bad_bif = write_file("bad.bif",
                                  "network n {\n}\nvariable a {\n  type discrete [ 2 ] { x, y }\n"
                                  "}\n");
  expect_one_line_error("bn sample --network '" + bad_bif.string() + "' --rows 3", "bad.bif:5:");
  expect_one_line_error(
      "bn score --data '" + d + "' --structure '" + ok_structure.string() + "' --score nonsense",
      "score");
  expect_one_line_error("bn sample --network '" + asia() + "' --rows -3", "rows");
  expect_one_line_error(
      "bn score --data '" + d + "' --structure '" + ok_structure.string() + "' --score bde",
      "prior network");
  expect_one_line_error(
      "bn score --data '" + d + "' --structure '" + ok_structure.string() + "' --ess 0",
      "equivalent sample size");
  const auto empty = write_file("empty.csv", "");
  expect_one_line_error("bn mcmc --data '" + empty.string() + "' --iterations 10 --burn-in 0",
                        "empty.csv:1:");
}

}  // namespace
}  // namespace fbrl::bn
