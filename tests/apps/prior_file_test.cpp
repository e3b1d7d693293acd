// Prior files: the paper domains written as a PomdpX file plus a prior file (JSON) reproduce the
// built-in agents exactly (same returns, steps and reinvigorations for the same seed), and bad
// prior files are refused with the file and the entry named.
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "experiment/params.hpp"
#include "experiment/prior_file.hpp"
#include "experiment/registry.hpp"
#include "experiment/runner.hpp"
#include "experiment_test_support.hpp"
#include "fbrl/bn/error.hpp"
#include "fbrl/domains/pomdpx.hpp"

namespace {

namespace ex = fbrl::apps::experiment;
namespace fs = std::filesystem;
using fbrl::testing::TempDir;

// Small settings: every agent takes a few seconds at most.
ex::Overrides small(const std::string& agent) {
  ex::Overrides o{{"episodes", "3"}, {"simulations", "40"}, {"particles", "30"},
                  {"horizon", "8"},  {"exploration", "20"}, {"seed", "7"}};
  if (agent == "fba-pomcp") o["threshold"] = "-1";  // reinvigorate often: exercise the MH moves
  return o;
}

void write_files(const ex::Params& builtin, const fs::path& model, const fs::path& prior) {
  const fbrl::domains::FactoredDomain d = ex::make_factored_domain(builtin);
  {
    std::ofstream out(model);
    fbrl::domains::write_pomdpx(d, out);
  }
  std::ofstream(prior) << ex::prior_file_json(d).dump(1) << "\n";
}

TEST(PriorFile, PaperDomainsAsFilesReproduceTheBuiltInAgents) {
  TempDir tmp;
  for (const std::string domain : {"factored-tiger", "collision-avoidance", "gridworld"}) {
    const fs::path model = tmp / (domain + ".pomdpx");
    const fs::path prior = tmp / (domain + ".json");
    write_files(ex::resolve_params(domain, "pomcp", small("pomcp")), model, prior);
    for (const std::string agent :
         {"fba-pomcp", "knows-structure", "no-reinvigoration", "ba-pomcp"}) {
      SCOPED_TRACE(domain + " / " + agent);
      const ex::Params builtin = ex::resolve_params(domain, agent, small(agent));
      ex::Overrides file_overrides = small(agent);
      file_overrides["prior"] = prior.string();
      const ex::Params from_files = ex::resolve_params(model.string(), agent, file_overrides);
      EXPECT_DOUBLE_EQ(from_files.discount, builtin.discount);
      for (std::int64_t run = 0; run < 2; ++run) {
        const auto a = ex::play_run(builtin, run);
        const auto b = ex::play_run(from_files, run);
        ASSERT_TRUE(a && b);
        ASSERT_EQ(a->episodes.size(), b->episodes.size());
        for (std::size_t e = 0; e < a->episodes.size(); ++e) {
          EXPECT_EQ(a->episodes[e].ret, b->episodes[e].ret);
          EXPECT_EQ(a->episodes[e].steps, b->episodes[e].steps);
          EXPECT_EQ(a->episodes[e].reinvigorations, b->episodes[e].reinvigorations);
        }
      }
    }
  }
}

TEST(PriorFile, WithoutAPriorEveryNodeIsKnownAndAPriorMakesNodesLearned) {
  TempDir tmp;
  const fs::path model = tmp / "tiger.pomdpx";
  const fs::path prior = tmp / "tiger.json";
  write_files(ex::resolve_params("tiger", "pomcp", small("pomcp")), model, prior);
  ex::Params p = ex::resolve_params(model.string(), "fba-pomcp", small("fba-pomcp"));
  const auto known = ex::make_factored_domain(p);
  for (const auto& flags : known.learned) {
    for (bool learned : flags) EXPECT_FALSE(learned);
  }
  p.prior = prior.string();
  const auto d = ex::make_factored_domain(p);
  EXPECT_TRUE(d.learned[2][1]);  // hear | listen
  EXPECT_EQ(d.prior_totals[2][1], 10.0);
  EXPECT_EQ(d.proposal.edges[2].size(), 1U);  // tiger' -> hear, probability 1/2
}

void expect_refused(const std::string& json, const std::string& needle) {
  TempDir tmp;
  const fs::path model = tmp / "tiger.pomdpx";
  write_files(ex::resolve_params("tiger", "pomcp", small("pomcp")), model, tmp / "unused.json");
  std::ofstream(tmp / "p.json") << json;
  ex::Params p = ex::resolve_params(model.string(), "fba-pomcp", small("fba-pomcp"));
  p.prior = (tmp / "p.json").string();
  try {
    (void)ex::make_factored_domain(p);
    FAIL() << "accepted " << json;
  } catch (const fbrl::InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(PriorFile, BadFilesAreRefusedNamingTheEntry) {
  expect_refused("{", "not valid JSON");
  expect_refused(R"({"nodes": [{"action": "jump", "node": "hear", "total": 5}]})",
                 "nodes[0]: unknown action 'jump'");
  expect_refused(R"({"nodes": [{"action": "listen", "node": "tiger", "total": 5}]})",
                 "is not a next-state (x') or observation node");
  expect_refused(R"({"nodes": [{"action": "listen", "node": "hear", "total": 5}]})",
                 "no 'mean' and no 'mean_model'");
  expect_refused(
      R"({"nodes": [{"action": "listen", "node": "hear", "total": 5, "candidates": ["tiger'"],
          "mean": {"parents": ["tiger'"], "rows": [[0.5, 0.5], [0.6, 0.3]]}}]})",
      "row 1 of the mean does not sum to 1");
  // The true parent tiger' is neither required nor a candidate: the truth gets probability 0.
  expect_refused(
      R"({"nodes": [{"action": "listen", "node": "hear", "total": 5,
          "mean": {"rows": [[0.5, 0.5]]}}]})",
      "prior of node 'hear' under action 'listen': the domain's own graph has the parent "
      "'tiger'', which is neither required nor a candidate");
  expect_refused(R"({"nodes": [], "extra": 1})", "unknown key 'extra'");
}

TEST(PriorFile, AMeanModelFileAndListedParentOrder) {
  TempDir tmp;
  const fs::path model = tmp / "tiger.pomdpx";
  write_files(ex::resolve_params("tiger", "pomcp", small("pomcp")), model, tmp / "unused.json");
  // The mean model: the same file (its hear | listen is the truth, 0.85).
  std::ofstream(tmp / "p.json") << R"({"mean_model": "tiger.pomdpx", "nodes": [
      {"action": "listen", "node": "hear", "candidates": ["tiger'"], "total": 4}]})";
  ex::Params p = ex::resolve_params(model.string(), "fba-pomcp", small("fba-pomcp"));
  p.prior = (tmp / "p.json").string();
  const auto d = ex::make_factored_domain(p);
  EXPECT_DOUBLE_EQ(d.prior_model[2].table(1).expected(0, 0), 0.85);
  EXPECT_EQ(d.prior_totals[2][1], 4.0);
}

}  // namespace
