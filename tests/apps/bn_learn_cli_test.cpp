// Command-line tests of `fbrl bn learn|compare` and `fbrl bn mcmc --sampler order`: results
// checked against the library on the same data, files written completely, constraints honoured,
// and bad input -> exit code 2 with one line saying what and where.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "bn_cli_test_support.hpp"
#include "fbrl/bn/bn.hpp"

namespace fbrl::bn {
namespace {

namespace fs = std::filesystem;

using namespace cli_test;

std::string sprinkler() { return std::string(FBRL_BN_TEST_DATA_DIR) + "/sprinkler.bif"; }

// 1000 rows of sprinkler written by the CLI, and the same data read back by the library.
std::string sprinkler_csv() {
  const fs::path csv = work_dir() / "sprinkler.csv";
  const CliRun r = run("bn sample --network '" + sprinkler() +
                       "' --rows 1000 --seed 42 --output '" + csv.string() + "'");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return csv.string();
}

std::vector<std::string> names(const nlohmann::json& list) {
  std::vector<std::string> out;
  for (const auto& x : list) out.push_back(x.get<std::string>());
  return out;
}

TEST(BnLearnCli, HillClimbingAndTabuMatchTheLibrary) {
  const std::string csv = sprinkler_csv();
  const BayesNet net = read_bif(sprinkler());
  const Dataset data = read_csv(csv);
  for (const std::string method : {"hc", "tabu"}) {
    const CliRun r =
        run("bn learn --data '" + csv + "' --method " + method + " --restarts 3 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    BDScore score(data, PriorCounts::bdeu(1.0));
    const StructurePrior prior(0, 4);
    SearchResult lib;
    if (method == "hc") {
      HillClimbOptions o;
      o.restarts = 3;
      Rng rng(1);
      lib = hill_climb(score, prior, o, rng);
    } else {
      lib = tabu_search(score, prior, {});
    }
    EXPECT_NEAR(j["score"].get<double>(), lib.score, 1e-9) << method;
    for (int c = 0; c < 4; ++c) {
      std::vector<std::string> expected;
      for (int p : lib.structure.parents(c)) expected.push_back(data.space.variable(p).name);
      EXPECT_EQ(names(j["parents"][data.space.variable(c).name]), expected) << method;
    }
  }
}

TEST(BnLearnCli, WritesAFittedBifAtomicallyAndCompareReadsIt) {
  const std::string csv = sprinkler_csv();
  const fs::path out = work_dir() / "learned.bif";
  const CliRun r =
      run("bn learn --data '" + csv + "' --method tabu --output '" + out.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const BayesNet learned = read_bif(out.string());
  learned.network.validate_probabilities(1e-9);
  for (const auto& entry : fs::directory_iterator(work_dir())) {
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos);
  }
  // Tabu finds the true equivalence class on these data.
  const CliRun c = run("bn compare '" + sprinkler() + "' '" + out.string() + "' --json");
  ASSERT_EQ(c.exit_code, 0) << c.err;
  const auto j = nlohmann::json::parse(c.out);
  EXPECT_EQ(j["cpdag_shd"].get<int>(), 0);
  EXPECT_TRUE(j["markov_equivalent"].get<bool>());
  const CliRun same = run("bn compare '" + sprinkler() + "' '" + sprinkler() + "'");
  EXPECT_NE(same.out.find("shd 0 "), std::string::npos) << same.out;
  // A parent list compared with the BIF: one edge missing.
  const fs::path list =
      write_file("three.txt", "sprinkler: cloudy\nrain: cloudy\nwet_grass: rain\n");
  const CliRun d = run("bn compare '" + sprinkler() + "' '" + list.string() + "' --json");
  ASSERT_EQ(d.exit_code, 0) << d.err;
  const auto k = nlohmann::json::parse(d.out);
  EXPECT_EQ(k["shd"].get<int>(), 1);
  EXPECT_EQ(k["missing"].get<int>(), 1);
}

TEST(BnLearnCli, ConstraintsAreHonoured) {
  const std::string csv = sprinkler_csv();
  const fs::path black =
      write_file("black.txt", "# no edge into wet_grass from rain\nrain -> wet_grass\n");
  const fs::path white = write_file("white.txt", "cloudy, wet_grass\n");
  const CliRun r = run("bn learn --data '" + csv + "' --blacklist '" + black.string() +
                       "' --whitelist '" + white.string() + "' --max-parents 1 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const auto wet = names(j["parents"]["wet_grass"]);
  EXPECT_EQ(wet, std::vector<std::string>{"cloudy"});
  for (const auto& [child, parents] : j["parents"].items()) EXPECT_LE(parents.size(), 1u) << child;
}

TEST(BnLearnCli, OrderSamplerFindsTheVStructure) {
  const std::string csv = sprinkler_csv();
  const CliRun r = run("bn mcmc --data '" + csv +
                       "' --sampler order --iterations 1000 --burn-in 100 --seed 2 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["sampler"].get<std::string>(), "order");
  int found = 0;
  for (const auto& e : j["edges"]) {
    if (e["to"] == "wet_grass" && (e["from"] == "rain" || e["from"] == "sprinkler")) {
      EXPECT_GT(e["probability"].get<double>(), 0.99);
      ++found;
    }
  }
  EXPECT_EQ(found, 2);
  EXPECT_EQ(names(j["best"]["parents"]["wet_grass"]),
            (std::vector<std::string>{"sprinkler", "rain"}));
}

TEST(BnLearnCli, BadInputIsOneLineAndExitCodeTwo) {
  const std::string csv = sprinkler_csv();
  const fs::path bad = write_file("bad.txt", "rain -> wet_grass\nrain wet_grass cloudy\n");
  expect_one_line_error("bn learn --data '" + csv + "' --blacklist '" + bad.string() + "'",
                        "bad.txt:2:");
  const fs::path unknown = write_file("unknown.txt", "rain -> snow\n");
  expect_one_line_error("bn learn --data '" + csv + "' --whitelist '" + unknown.string() + "'",
                        "unknown variable 'snow'");
  const fs::path both = write_file("both.txt", "rain -> wet_grass\n");
  expect_one_line_error("bn learn --data '" + csv + "' --whitelist '" + both.string() +
                            "' --blacklist '" + both.string() + "'",
                        "both whitelisted and blacklisted");
  expect_one_line_error("bn learn --data '" + csv + "' --method anneal", "--method");
  const fs::path cyc = write_file("cycle.txt", "rain -> cloudy\ncloudy -> rain\n");
  expect_one_line_error("bn learn --data '" + csv + "' --whitelist '" + cyc.string() + "'",
                        "cycle");
  const fs::path a = write_file("a.txt", "rain: cloudy\n");
  expect_one_line_error("bn compare '" + a.string() + "' '" + a.string() + "'", "--data");
  expect_one_line_error("bn mcmc --data '" + csv + "' --sampler order --iterations 0",
                        "--iterations 0");
}

}  // namespace
}  // namespace fbrl::bn
