// The experiment runner's library: parameters, registry, statistics, outputs, determinism across
// threads and shards, resume, merge, plot and reproduce. Runs use the built-in test models
// (domain `coin`, agents `random` and `bayes-coin`), so they take milliseconds.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "experiment/params.hpp"
#include "experiment/plot.hpp"
#include "experiment/registry.hpp"
#include "experiment/reproduce.hpp"
#include "experiment/runner.hpp"
#include "experiment/stats.hpp"
#include "experiment_test_support.hpp"
#include "fbrl/bn/error.hpp"
#include "fbrl/domains/presets.hpp"
#include "fbrl_test.hpp"

namespace fbrl::apps::experiment {
namespace {

using fbrl::testing::count_lines;
using fbrl::testing::kDeadPid;
using fbrl::testing::slurp;
using fbrl::testing::TempDir;
using fbrl::testing::without_timing;

ExecutionOptions quiet(int threads = 1) {
  ExecutionOptions o;
  o.threads = threads;
  o.progress = false;
  return o;
}

Params coin(std::int64_t runs, std::int64_t episodes, const std::string& agent = "bayes-coin",
            Overrides extra = {}) {
  extra["runs"] = std::to_string(runs);
  extra["episodes"] = std::to_string(episodes);
  extra["seed"] = std::to_string(fbrl::testing::seed(runs * 1000 + episodes));
  return resolve_params("coin", agent, extra);
}

ExperimentSpec spec_of(const Params& p, const fs::path& out, Shard shard = {}) {
  ExperimentSpec s;
  s.params = p;
  s.out = out;
  s.shard = shard;
  return s;
}

// Throws InvalidArgument whose message contains `needle`.
template <class F>
void expect_invalid(F&& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no exception; expected one mentioning '" << needle << "'";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

// --- parameters ---------------------------------------------------------------------------------

TEST(ExperimentParams, DomainPresetsAndDerivedDefaults) {
  const Params ft = resolve_params("factored-tiger", "fba-pomcp", {});
  EXPECT_EQ(ft.tiger_features, 7);
  EXPECT_DOUBLE_EQ(ft.exploration, 110.0);  // reward range 10 - (-100)
  EXPECT_EQ(ft.search_depth, ft.horizon);
  EXPECT_EQ(resolve_params("tiger", "pomcp", {}).tiger_features, 0);
  const Params ca = resolve_params("collision-avoidance", "fba-pomcp", {{"ca_width", "9"}});
  EXPECT_DOUBLE_EQ(ca.exploration, 1000.0);
  EXPECT_EQ(ca.horizon, 8);  // width - 1
  EXPECT_DOUBLE_EQ(resolve_params("gridworld", "ba-pomcp", {}).exploration, 1.0);
  const Params h = resolve_params("gridworld", "ba-pomcp", {{"horizon", "50"}});
  EXPECT_EQ(h.search_depth, 50);
  const Params d = resolve_params(
      "gridworld", "ba-pomcp", {{"horizon", "50"}, {"search-depth", "7"}, {"exploration", "3.5"}});
  EXPECT_EQ(d.search_depth, 7);
  EXPECT_DOUBLE_EQ(d.exploration, 3.5);
  EXPECT_EQ(resolve_params("gridworld", "ba-pomcp", {{"particles", "1e3"}}).particles, 1000);
  EXPECT_DOUBLE_EQ(resolve_params("gridworld", "ba-pomcp", {{"threshold", "-2.5"}}).threshold,
                   -2.5);
}

TEST(ExperimentParams, RejectsBadValuesNamingTheFlag) {
  auto with = [](const std::string& k, const std::string& v) {
    return [k, v] { (void)resolve_params("gridworld", "fba-pomcp", {{k, v}}); };
  };
  expect_invalid(with("particles", "-5"), "--particles");
  expect_invalid(with("particles", "0"), "--particles");
  expect_invalid(with("particles", "many"), "expected an integer");
  expect_invalid(with("particles", "2.5"), "expected an integer");
  expect_invalid(with("discount", "0"), "(0, 1]");
  expect_invalid(with("discount", "1.5"), "--discount");
  expect_invalid(with("discount", "-1"), "--discount");
  expect_invalid(with("discount", "nan"), "--discount");
  expect_invalid(with("threshold", "0"), "--threshold");
  expect_invalid(with("threshold", "3"), "--threshold");
  expect_invalid(with("runs", "0"), "--runs");
  expect_invalid(with("seed", "-1"), "--seed");
  expect_invalid(with("resampling", "magic"), "systematic");
  expect_invalid(with("tree_reuse", "maybe"), "true or false");
  expect_invalid(with("no_such_thing", "1"), "unknown parameter");
  expect_invalid(with("tiger_features", "3"), "does not apply to domain 'gridworld'");
  EXPECT_NO_THROW((void)resolve_params("gridworld", "fba-pomcp", {{"tiger_features", "3"}},
                                       Applicability::kIgnore));
  expect_invalid([] { (void)resolve_params("nowhere", "fba-pomcp", {}); }, "unknown domain");
  expect_invalid([] { (void)resolve_params("tiger", "nobody", {}); }, "unknown agent");
  expect_invalid([] { (void)resolve_params("missing-file.pomdp", "pomcp", {}); }, "cannot read");
  EXPECT_DOUBLE_EQ(resolve_params("gridworld", "fba-pomcp", {{"discount", "1"}}).discount, 1.0);
}

TEST(ExperimentParams, JsonRoundTripIsExact) {
  const Params p = resolve_params("collision-avoidance", "knows-structure",
                                  {{"runs", "3"},
                                   {"episodes", "4"},
                                   {"discount", "0.9"},
                                   {"ca_prior_stay", "0.123456789012345"},
                                   {"tree_reuse", "true"}});
  const auto j = to_json(p);
  EXPECT_FALSE(j.contains("grid_size"));  // parameters of other domains are left out
  EXPECT_TRUE(j.contains("ca_width"));
  EXPECT_EQ(to_json(params_from_json(j)), j);
  const Params q = resolve_params(p.domain, p.agent, overrides_from_json(j));
  EXPECT_EQ(to_json(q), j);
  const auto parsed = nlohmann::ordered_json::parse(j.dump());
  EXPECT_EQ(parsed, j);
}

// Configs written before --trigger replaced --threshold-scale still read, as the same trigger.
TEST(ExperimentParams, TheTriggersOldNameStillReads) {
  auto j = to_json(resolve_params("sysadmin", "fba-pomcp", {}));
  j.erase("trigger");
  j["threshold_scale"] = "observation-features";
  EXPECT_EQ(params_from_json(j).trigger, "log-likelihood-per-feature");
  EXPECT_EQ(overrides_from_json(j).at("trigger"), "log-likelihood-per-feature");
  j["threshold_scale"] = "none";
  EXPECT_EQ(params_from_json(j).trigger, "log-likelihood");
  j["threshold_scale"] = "sometimes";
  expect_invalid([&] { (void)params_from_json(j); }, "threshold_scale");
}

// --- registry ---------------------------------------------------------------------------------

TEST(ExperimentRegistry, TestModelsAndUnavailableNames) {
  const Params p = coin(1, 1);
  auto env = make_environment("coin", p);
  EXPECT_EQ(env->num_actions(), 2);
  EXPECT_DOUBLE_EQ(env->discount(), 0.95);
  EXPECT_NE(make_agent("random", "coin", p), nullptr);
  expect_invalid([&] { (void)make_agent("bayes-coin", "tiger", p); }, "supports only");
  expect_invalid([&] { (void)make_agent("fba-pomcp", "coin", p); }, "does not support");
  // Every paper agent runs on every paper domain (tiny settings: this checks the wiring only).
  for (const char* domain : {"tiger", "factored-tiger", "collision-avoidance", "gridworld"}) {
    for (const char* agent : {"pomcp", "fba-pomcp", "knows-structure", "knows-structure-is",
                              "no-reinvigoration", "ba-pomcp"}) {
      const Params q = resolve_params(domain, agent,
                                      {{"episodes", "1"},
                                       {"horizon", "4"},
                                       {"particles", "8"},
                                       {"simulations", "8"},
                                       {"seed", "7"}});
      const auto run = play_run(q, 0);
      ASSERT_TRUE(run.has_value()) << domain << " " << agent;
      EXPECT_GE(run->episodes[0].steps, 1) << domain << " " << agent;
      EXPECT_LE(run->episodes[0].steps, 4) << domain << " " << agent;
    }
    // The UCB constant's default is the reward range the domain itself reports.
    EXPECT_DOUBLE_EQ(resolve_params(domain, "pomcp", {}).exploration,
                     domains::make_preset(domain).reward_range)
        << domain;
  }
  // Parameters that only the domain's factory checks fail before any run.
  expect_invalid(
      [] {
        (void)make_environment("collision-avoidance", resolve_params("collision-avoidance", "pomcp",
                                                                     {{"ca_height", "6"}}));
      },
      "");
  EXPECT_EQ(domain_label("collision-avoidance"), "Collision Avoidance");
  EXPECT_EQ(domain_label("models/hallway.pomdp"), "hallway");
}

TEST(ExperimentRegistry, PomdpFile) {
  TempDir tmp;
  const fs::path file = tmp / "tiger.pomdp";
  std::ofstream(file) << "discount: 0.9\nvalues: reward\nstates: tl tr\n"
                         "actions: listen open-left open-right\nobservations: tl tr\n"
                         "T:listen\nidentity\nT:open-left\nuniform\nT:open-right\nuniform\n"
                         "O:listen\n0.85 0.15\n0.15 0.85\nO:open-left\nuniform\n"
                         "O:open-right\nuniform\nR:listen : * : * : * -1\n"
                         "R:open-left : tl : * : * -100\nR:open-left : tr : * : * 10\n"
                         "R:open-right : tl : * : * 10\nR:open-right : tr : * : * -100\n";
  const std::string path = file.string();
  const Params p = resolve_params(
      path, "pomcp",
      {{"episodes", "2"}, {"simulations", "16"}, {"particles", "16"}, {"horizon", "5"}});
  EXPECT_DOUBLE_EQ(p.discount, 0.9);       // from the file
  EXPECT_DOUBLE_EQ(p.exploration, 110.0);  // its reward range
  EXPECT_DOUBLE_EQ(resolve_params(path, "pomcp", {{"discount", "0.5"}}).discount, 0.5);
  EXPECT_FALSE(to_json(p).contains("tiger_features"));
  const auto run = play_run(p, 0);
  ASSERT_TRUE(run.has_value());
  EXPECT_EQ(run->episodes.size(), 2u);
  // BA-POMCP on the file: the prior's means are the file itself, or --prior-pomdp.
  EXPECT_DOUBLE_EQ(p.prior_total, 10.0);
  const Params ba = resolve_params(path, "ba-pomcp",
                                   {{"episodes", "3"},
                                    {"simulations", "16"},
                                    {"particles", "16"},
                                    {"horizon", "5"},
                                    {"prior_total", "4"}});
  EXPECT_TRUE(to_json(ba).contains("prior_total"));
  const auto ba_run = play_run(ba, 0);
  ASSERT_TRUE(ba_run.has_value());
  EXPECT_EQ(ba_run->episodes.size(), 3u);
  const fs::path small = tmp / "small.pomdp";
  std::ofstream(small) << "discount: 0.9\nvalues: reward\nstates: 1\nactions: 3\n"
                          "observations: 2\nT:*\nidentity\nO:*\nuniform\n";
  Params mismatched = ba;
  mismatched.prior_pomdp = small.string();
  expect_invalid([&] { (void)make_agent("ba-pomcp", path, mismatched); }, "1 states");
  Params missing = ba;
  missing.prior_pomdp = (tmp / "absent.pomdp").string();
  EXPECT_THROW((void)make_agent("ba-pomcp", path, missing), Error);
  expect_invalid(
      [&] {
        (void)resolve_params("tiger", "ba-pomcp", {{"prior_pomdp", path}});
      },
      "does not apply");
  // Rewards that depend on the observation cannot be a BA-POMCP model.
  const fs::path by_obs = tmp / "by-observation.pomdp";
  std::ofstream(by_obs) << "discount: 0.9\nvalues: reward\nstates: 2\nactions: 1\n"
                           "observations: 2\nT:*\nidentity\nO:*\nuniform\n"
                           "R:* : * : * : 1 1\n";
  expect_invalid(
      [&] {
        (void)make_agent("ba-pomcp", by_obs.string(),
                         resolve_params(by_obs.string(), "ba-pomcp", {{"episodes", "1"}}));
      },
      "depend on the observation");
  expect_invalid([&] { (void)make_agent("fba-pomcp", path, p); }, "needs a factored domain");
}

// --- statistics -------------------------------------------------------------------------------

TEST(ExperimentStats, StudentTInterval) {
  // Reference quantiles t_{0.975, dof} (standard tables, 6 decimals).
  EXPECT_NEAR(student_t_quantile(0.975, 1), 12.706205, 1e-6);
  EXPECT_NEAR(student_t_quantile(0.975, 2), 4.302653, 1e-6);
  EXPECT_NEAR(student_t_quantile(0.975, 29), 2.045230, 1e-6);
  const std::vector<double> x = {1.0, 2.0, 3.0};
  const Interval ci = t_interval(x);
  EXPECT_EQ(ci.n, 3);
  EXPECT_DOUBLE_EQ(ci.mean, 2.0);
  EXPECT_NEAR(ci.std_error, 1.0 / std::sqrt(3.0), 1e-15);
  EXPECT_NEAR(ci.high - ci.mean, 4.302653 / std::sqrt(3.0), 1e-6);
  EXPECT_NEAR(ci.mean - ci.low, ci.high - ci.mean, 1e-12);
  const std::vector<double> one = {5.0};
  EXPECT_DOUBLE_EQ(t_interval(one).mean, 5.0);
  EXPECT_TRUE(std::isnan(t_interval(one).low));
  EXPECT_TRUE(std::isnan(t_interval({}).mean));
}

// --- shards -----------------------------------------------------------------------------------

TEST(ExperimentShard, ParseAndSlurm) {
  EXPECT_EQ(parse_shard("2/3"), (Shard{2, 3}));
  for (const char* bad : {"0/2", "3/2", "a/b", "2", "1/0", "/2", "1/", "-1/2"})
    expect_invalid([&] { (void)parse_shard(bad); }, "--shard");
  const Shard s{2, 3};
  EXPECT_TRUE(s.contains(1));
  EXPECT_TRUE(s.contains(4));
  EXPECT_FALSE(s.contains(0));
  auto env = [](std::map<std::string, std::string> vars) {
    return [vars](const char* name) -> const char* {
      auto it = vars.find(name);
      return it == vars.end() ? nullptr : it->second.c_str();
    };
  };
  EXPECT_FALSE(shard_from_slurm(env({})).has_value());
  EXPECT_EQ(*shard_from_slurm(env({{"SLURM_ARRAY_TASK_ID", "5"},
                                   {"SLURM_ARRAY_TASK_MIN", "4"},
                                   {"SLURM_ARRAY_TASK_COUNT", "3"}})),
            (Shard{2, 3}));
  EXPECT_EQ(*shard_from_slurm(env({{"SLURM_ARRAY_TASK_ID", "0"},
                                   {"SLURM_ARRAY_TASK_MIN", "0"},
                                   {"SLURM_ARRAY_TASK_COUNT", "4"}})),
            (Shard{1, 4}));
  expect_invalid(
      [&] {
        (void)shard_from_slurm(env({{"SLURM_ARRAY_TASK_ID", "9"},
                                    {"SLURM_ARRAY_TASK_MIN", "4"},
                                    {"SLURM_ARRAY_TASK_COUNT", "3"}}));
      },
      "shard");
}

// --- runs and files ---------------------------------------------------------------------------

TEST(ExperimentRunner, TinyExperimentWritesWellFormedFiles) {
  TempDir tmp;
  const Params p = coin(2, 3);
  const fs::path out = tmp / "tiny";
  const BatchOutcome outcome = run_experiments({spec_of(p, out)}, quiet(2));
  ASSERT_EQ(outcome.experiments.size(), 1u);
  EXPECT_TRUE(outcome.experiments[0].complete());
  EXPECT_FALSE(outcome.interrupted);

  const auto config = nlohmann::ordered_json::parse(slurp(out / "config.json"));
  EXPECT_EQ(config["experiment"], to_json(p));
  EXPECT_EQ(config["shard"], "1/1");
  EXPECT_FALSE(config["git_revision"].get<std::string>().empty());
  EXPECT_FALSE(config["fbrl_version"].get<std::string>().empty());

  std::istringstream lines(slurp(out / "episodes.jsonl"));
  std::string line;
  std::vector<std::vector<double>> returns(2);
  int n = 0;
  while (std::getline(lines, line)) {
    const auto j = nlohmann::json::parse(line);
    for (const char* key : {"run", "episode", "return", "steps", "seconds_per_step",
                            "reinvigorations", "belief_failures", "domain", "agent"})
      EXPECT_TRUE(j.contains(key)) << key;
    EXPECT_EQ(j["run"], n / 3);
    EXPECT_EQ(j["episode"], n % 3);
    EXPECT_EQ(j["domain"], "coin");
    EXPECT_EQ(j["agent"], "bayes-coin");
    EXPECT_EQ(j["steps"], 10);  // coin_flips; the episode ends on its last flip
    EXPECT_GE(j["seconds_per_step"].get<double>(), 0.0);
    const double r = j["return"].get<double>();
    EXPECT_LE(std::fabs(r), (1 - std::pow(0.95, 10)) / 0.05 + 1e-12);
    returns[static_cast<std::size_t>(n / 3)].push_back(r);
    ++n;
  }
  EXPECT_EQ(n, 6);

  std::istringstream csv(slurp(out / "summary.csv"));
  std::getline(csv, line);
  EXPECT_EQ(line, "episode,runs,mean,std_error,ci95_low,ci95_high,mean_steps,mean_reinvigorations");
  for (int e = 0; e < 3; ++e) {
    ASSERT_TRUE(std::getline(csv, line));
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) f.push_back(cell);
    ASSERT_EQ(f.size(), 8u) << line;
    EXPECT_EQ(std::stoll(f[0]), e);
    EXPECT_EQ(std::stoll(f[1]), 2);
    const double mean = std::stod(f[2]);
    EXPECT_NEAR(mean, (returns[0][e] + returns[1][e]) / 2, 1e-12);
    EXPECT_LE(std::stod(f[4]), mean);
    EXPECT_GE(std::stod(f[5]), mean);
    EXPECT_DOUBLE_EQ(std::stod(f[6]), 10.0);
  }
  EXPECT_FALSE(std::getline(csv, line));
  EXPECT_NE(outcome.experiments[0].closing_line.find("95% CI"), std::string::npos);
  EXPECT_EQ(count_lines(slurp(run_file(out, 1))), 3u);
}

TEST(ExperimentRunner, ResultsDoNotDependOnThreads) {
  TempDir tmp;
  const Params p = coin(6, 4);
  (void)run_experiments({spec_of(p, tmp / "t1")}, quiet(1));
  (void)run_experiments({spec_of(p, tmp / "t2")}, quiet(2));
  EXPECT_EQ(without_timing(slurp(tmp / "t1" / "episodes.jsonl")),
            without_timing(slurp(tmp / "t2" / "episodes.jsonl")));
  EXPECT_EQ(slurp(tmp / "t1" / "summary.csv"), slurp(tmp / "t2" / "summary.csv"));
  EXPECT_EQ(count_lines(slurp(tmp / "t1" / "episodes.jsonl")), 24u);
}

// The rollout policies through the runner: every planning agent accepts `preferred` on the
// domains that have preferred actions (FBA-POMCP's, BA-POMCP's and POMCP's simulated states), a
// domain without them refuses it naming itself and the option, and the results of a preferred
// rollout and of a CPU-time budget do not depend on the threads.
TEST(ExperimentRegistry, RolloutPolicies) {
  for (const char* domain : {"gridworld", "rocksample"}) {
    for (const char* agent : {"pomcp", "fba-pomcp", "knows-structure", "ba-pomcp"}) {
      if (std::string(domain) == "rocksample" && std::string(agent) == "ba-pomcp") continue;
      const Params q = resolve_params(domain, agent,
                                      {{"episodes", "1"},
                                       {"horizon", "4"},
                                       {"particles", "8"},
                                       {"simulations", "8"},
                                       {"rollout", "preferred"},
                                       {"seed", "7"}});
      const auto run = play_run(q, 0);
      ASSERT_TRUE(run.has_value()) << domain << " " << agent;
      EXPECT_GE(run->episodes[0].steps, 1) << domain << " " << agent;
    }
  }
  for (const char* domain : {"tiger", "factored-tiger", "collision-avoidance", "sysadmin"}) {
    const Params q = resolve_params(domain, "pomcp", {{"rollout", "preferred"}});
    try {
      (void)make_agent("pomcp", domain, q);
      ADD_FAILURE() << domain << " accepted the preferred rollout";
    } catch (const InvalidArgument& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("rollout 'preferred'"), std::string::npos) << what;
      EXPECT_NE(what.find("'" + make_factored_domain(q).name + "'"), std::string::npos) << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
  }
  expect_invalid(
      [] {
        (void)resolve_params("rocksample", "pomcp", {{"rollout", "greedy"}});
      },
      "--rollout");
  expect_invalid(
      [] {
        (void)resolve_params("rocksample", "pomcp", {{"planning_cpu_seconds", "-1"}});
      },
      "--planning-cpu-seconds");
}

TEST(ExperimentRunner, PreferredRolloutResultsDoNotDependOnThreads) {
  TempDir tmp;
  const Params p = resolve_params("rocksample", "pomcp",
                                  {{"runs", "4"},
                                   {"episodes", "1"},
                                   {"horizon", "8"},
                                   {"particles", "50"},
                                   {"simulations", "64"},
                                   {"planning_cpu_seconds", "1000"},
                                   {"rollout", "preferred"},
                                   {"seed", "11"}});
  (void)run_experiments({spec_of(p, tmp / "t1")}, quiet(1));
  (void)run_experiments({spec_of(p, tmp / "t2")}, quiet(2));
  EXPECT_EQ(without_timing(slurp(tmp / "t1" / "episodes.jsonl")),
            without_timing(slurp(tmp / "t2" / "episodes.jsonl")));
  EXPECT_EQ(slurp(tmp / "t1" / "summary.csv"), slurp(tmp / "t2" / "summary.csv"));
  EXPECT_NE(slurp(tmp / "t1" / "config.json").find("\"rollout\": \"preferred\""),
            std::string::npos);
}

TEST(ExperimentRunner, TwoShardsMergedEqualOneRun) {
  TempDir tmp;
  const Params p = coin(5, 3);
  (void)run_experiments({spec_of(p, tmp / "all")}, quiet(2));
  const BatchOutcome s1 = run_experiments({spec_of(p, tmp / "s1", {1, 2})}, quiet(1));
  const BatchOutcome s2 = run_experiments({spec_of(p, tmp / "s2", {2, 2})}, quiet(2));
  EXPECT_EQ(s1.experiments[0].runs_in_shard, 3);  // runs 0, 2, 4
  EXPECT_EQ(s2.experiments[0].runs_in_shard, 2);  // runs 1, 3
  EXPECT_TRUE(fs::exists(run_file(tmp / "s1", 4)));
  EXPECT_FALSE(fs::exists(run_file(tmp / "s1", 1)));
  const ExperimentOutcome merged = merge_experiments({tmp / "s2", tmp / "s1"}, tmp / "merged");
  EXPECT_TRUE(merged.complete());
  EXPECT_EQ(without_timing(slurp(tmp / "all" / "episodes.jsonl")),
            without_timing(slurp(tmp / "merged" / "episodes.jsonl")));
  EXPECT_EQ(slurp(tmp / "all" / "summary.csv"), slurp(tmp / "merged" / "summary.csv"));
  const auto config = nlohmann::ordered_json::parse(slurp(tmp / "merged" / "config.json"));
  EXPECT_EQ(config["shard"], "1/1");
  EXPECT_EQ(config["experiment"], to_json(p));
}

TEST(ExperimentRunner, MergeRefusesDuplicatesAndDifferentExperiments) {
  TempDir tmp;
  const Params p = coin(4, 2);
  (void)run_experiments({spec_of(p, tmp / "s1", {1, 2})}, quiet());
  (void)run_experiments({spec_of(p, tmp / "s2", {2, 2})}, quiet());
  (void)run_experiments({spec_of(p, tmp / "whole")}, quiet());
  expect_invalid(
      [&] {
        (void)merge_experiments({tmp / "s1", tmp / "whole"}, tmp / "m1");
      },
      "the shards of one split");
  expect_invalid(
      [&] {
        (void)merge_experiments({tmp / "s1", tmp / "s1"}, tmp / "m1");
      },
      "are both shard 1/2");
  Params other = p;
  other.seed += 1;
  (void)run_experiments({spec_of(other, tmp / "o2", {2, 2})}, quiet());
  (void)run_experiments({spec_of(other, tmp / "other")}, quiet());
  expect_invalid([&] { (void)merge_experiments({tmp / "s1", tmp / "o2"}, tmp / "m2"); }, "'seed'");
  expect_invalid(
      [&] {
        (void)merge_experiments({tmp / "s1", tmp / "s2"}, tmp / "other");
      },
      "already holds another experiment");
  expect_invalid(
      [&] {
        (void)merge_experiments({tmp / "s1", tmp / "nothing"}, tmp / "m3");
      },
      "not an experiment folder");
  EXPECT_FALSE(fs::exists(tmp / "m1"));
  EXPECT_FALSE(fs::exists(tmp / "m2"));
  EXPECT_FALSE(fs::exists(tmp / "m3"));
}

TEST(ExperimentRunner, MergeRefusesAMissingOrIncompleteShardNamingIt) {
  TempDir tmp;
  const Params p = coin(7, 2);
  for (std::int64_t i = 1; i <= 3; ++i)
    (void)run_experiments({spec_of(p, tmp / ("s" + std::to_string(i)), {i, 3})}, quiet());
  expect_invalid(
      [&] {
        (void)merge_experiments({tmp / "s1", tmp / "s3"}, tmp / "m");
      },
      "shard 2/3 is missing");
  expect_invalid([&] { (void)merge_experiments({tmp / "s2"}, tmp / "m"); },
                 "shards 1/3, 3/3 are missing");
  fs::remove(run_file(tmp / "s2", 4));  // shard 2/3 holds runs 1 and 4
  expect_invalid(
      [&] {
        (void)merge_experiments({tmp / "s1", tmp / "s2", tmp / "s3"}, tmp / "m");
      },
      "shard 2/3 ('" + (tmp / "s2").string() + "') is incomplete: 1 of its runs missing (run 4)");
  EXPECT_FALSE(fs::exists(tmp / "m"));
}

TEST(ExperimentRunner, MergeRefusesShardsOfAnotherRevision) {
  TempDir tmp;
  const Params p = coin(4, 2);
  (void)run_experiments({spec_of(p, tmp / "s1", {1, 2})}, quiet());
  (void)run_experiments({spec_of(p, tmp / "s2", {2, 2})}, quiet());
  auto config = nlohmann::ordered_json::parse(slurp(tmp / "s2" / "config.json"));
  config["git_revision"] = "0000000-elsewhere";
  std::ofstream(tmp / "s2" / "config.json") << config.dump(2) << "\n";
  expect_invalid(
      [&] {
        (void)merge_experiments({tmp / "s1", tmp / "s2"}, tmp / "m");
      },
      "0000000-elsewhere");
  EXPECT_FALSE(fs::exists(tmp / "m"));
}

TEST(ExperimentRunner, MergingAgainGivesTheSameFiles) {
  TempDir tmp;
  const Params p = coin(5, 3);
  (void)run_experiments({spec_of(p, tmp / "s1", {1, 2})}, quiet());
  (void)run_experiments({spec_of(p, tmp / "s2", {2, 2})}, quiet());
  (void)merge_experiments({tmp / "s1", tmp / "s2"}, tmp / "m");
  // Every file but the folder's lock file (it holds the pid of the last writer).
  const auto files = [&] {
    std::map<std::string, std::string> out;
    for (const auto& e : fs::recursive_directory_iterator(tmp / "m"))
      if (e.is_regular_file() && e.path().filename() != ".fbrl-lock")
        out[fs::relative(e.path(), tmp / "m").string()] = slurp(e.path());
    return out;
  };
  const auto first = files();
  EXPECT_EQ(first.size(), 3u + 5u);  // config, episodes, summary, 5 runs
  const ExperimentOutcome again = merge_experiments({tmp / "s2", tmp / "s1"}, tmp / "m");
  EXPECT_TRUE(again.complete());
  EXPECT_EQ(first, files());  // byte for byte, config.json included
}

TEST(ExperimentRunner, ResumeAfterLosingTheLastRunGivesTheSameFiles) {
  TempDir tmp;
  const Params p = coin(4, 3);
  (void)run_experiments({spec_of(p, tmp / "ref")}, quiet(2));
  const fs::path out = tmp / "cut";
  (void)run_experiments({spec_of(p, out)}, quiet(2));
  // What a kill leaves: the last run unfinished, aggregates stale, a temporary file.
  fs::remove(run_file(out, 3));
  fs::remove(out / "episodes.jsonl");
  const fs::path left = out / "runs" / (std::string("run-000003.jsonl.tmp-") + kDeadPid + "-1");
  std::ofstream(left) << "{\"run\":3,";
  // A temporary of a live process (init's pid: alive everywhere), as an `fbrl plot` drawing into
  // the folder has: the resume must not take it for a leftover.
  const fs::path live = out / "figure.gp.tmp-1-0";
  std::ofstream(live) << "set output";
  expect_invalid([&] { (void)run_experiments({spec_of(p, out)}, quiet()); }, "--resume");
  ExecutionOptions resume = quiet(2);
  resume.resume = true;
  Params changed = p;
  changed.particles = 7;
  expect_invalid([&] { (void)run_experiments({spec_of(changed, out)}, resume); }, "'particles'");
  expect_invalid([&] { (void)run_experiments({spec_of(p, out, {1, 2})}, resume); }, "shard");
  const BatchOutcome again = run_experiments({spec_of(p, out)}, resume);
  EXPECT_EQ(again.experiments[0].runs_resumed, 3);
  EXPECT_TRUE(again.experiments[0].complete());
  EXPECT_EQ(without_timing(slurp(tmp / "ref" / "episodes.jsonl")),
            without_timing(slurp(out / "episodes.jsonl")));
  EXPECT_EQ(slurp(tmp / "ref" / "summary.csv"), slurp(out / "summary.csv"));
  EXPECT_FALSE(fs::exists(left));
  EXPECT_TRUE(fs::exists(live));
}

TEST(ExperimentRunner, ReadingRunsRemovesNoTemporary) {
  // A reader (`fbrl plot` on a folder a run is writing) holds no lock: the temporary file of the
  // run being written must survive it, or the run's rename fails. Even a pid this machine does
  // not know: the writer may be a job on another node of a shared file system.
  TempDir tmp;
  const Params p = coin(4, 3);
  const fs::path out = tmp / "live";
  (void)run_experiments({spec_of(p, out)}, quiet(2));
  fs::remove(run_file(out, 3));
  const fs::path writing = out / "runs" / (std::string("run-000003.jsonl.tmp-") + kDeadPid + "-0");
  std::ofstream(writing) << "{\"run\":3,";
  const LoadedRuns loaded = load_runs(out, p);
  EXPECT_EQ(loaded.runs.size(), 3u);
  EXPECT_TRUE(loaded.problems.empty());
  EXPECT_TRUE(fs::exists(writing));
}

TEST(ExperimentRunner, ResumeMayAddRunsButNeverDropThem) {
  TempDir tmp;
  const Params four = coin(4, 3);
  (void)run_experiments({spec_of(four, tmp / "ref")}, quiet(2));
  Params two = four;
  two.runs = 2;
  const fs::path out = tmp / "grown";
  (void)run_experiments({spec_of(two, out)}, quiet(2));
  ExecutionOptions resume = quiet(2);
  resume.resume = true;
  Params one = four;
  one.runs = 1;
  expect_invalid([&] { (void)run_experiments({spec_of(one, out)}, resume); },
                 "it holds an experiment of 2 runs, not 1");
  Params other = four;
  other.particles = 7;  // a second difference is still named
  expect_invalid([&] { (void)run_experiments({spec_of(other, out)}, resume); }, "'particles'");
  const BatchOutcome grown = run_experiments({spec_of(four, out)}, resume);
  EXPECT_EQ(grown.experiments[0].runs_resumed, 2);
  EXPECT_EQ(grown.experiments[0].runs_finished, 4);
  // The same files as an experiment started with four runs.
  EXPECT_EQ(without_timing(slurp(tmp / "ref" / "episodes.jsonl")),
            without_timing(slurp(out / "episodes.jsonl")));
  EXPECT_EQ(slurp(tmp / "ref" / "summary.csv"), slurp(out / "summary.csv"));
  EXPECT_EQ(read_config(out).params.runs, 4);
}

TEST(ExperimentRunner, FolderWrittenBeforeAParameterExistedResumesAtItsDefault) {
  TempDir tmp;
  const Params p = coin(3, 2);
  const fs::path out = tmp / "old";
  ExecutionOptions limited = quiet(1);
  limited.run_limit = 1;
  (void)run_experiments({spec_of(p, out)}, limited);
  // An older fbrl had no `mcmc_draws`: drop the key from config.json as it would have.
  auto config = nlohmann::ordered_json::parse(slurp(out / "config.json"));
  ASSERT_TRUE(config["experiment"].contains("mcmc_draws"));
  config["experiment"].erase("mcmc_draws");
  std::ofstream(out / "config.json") << config.dump(2);
  ExecutionOptions resume = quiet(1);
  resume.resume = true;
  Params other = p;
  other.mcmc_draws = 2;
  expect_invalid([&] { (void)run_experiments({spec_of(other, out)}, resume); }, "'mcmc_draws'");
  const BatchOutcome done = run_experiments({spec_of(p, out)}, resume);
  EXPECT_TRUE(done.experiments[0].complete());
  EXPECT_EQ(done.experiments[0].runs_resumed, 1);
}

TEST(ExperimentRunner, RunLimitStopsAndResumeFinishes) {
  TempDir tmp;
  const Params p = coin(5, 2);
  (void)run_experiments({spec_of(p, tmp / "ref")}, quiet(2));
  ExecutionOptions limited = quiet(1);
  limited.run_limit = 2;
  const BatchOutcome first = run_experiments({spec_of(p, tmp / "out")}, limited);
  EXPECT_TRUE(first.limited);
  EXPECT_EQ(first.experiments[0].runs_finished, 2);
  EXPECT_EQ(count_lines(slurp(tmp / "out" / "episodes.jsonl")), 4u);  // the finished runs only
  limited.resume = true;
  (void)run_experiments({spec_of(p, tmp / "out")}, limited);
  ExecutionOptions rest = quiet(2);
  rest.resume = true;
  const BatchOutcome last = run_experiments({spec_of(p, tmp / "out")}, rest);
  EXPECT_FALSE(last.limited);
  EXPECT_EQ(last.experiments[0].runs_resumed, 4);
  EXPECT_EQ(without_timing(slurp(tmp / "ref" / "episodes.jsonl")),
            without_timing(slurp(tmp / "out" / "episodes.jsonl")));
  EXPECT_EQ(slurp(tmp / "ref" / "summary.csv"), slurp(tmp / "out" / "summary.csv"));
}

TEST(ExperimentRunner, StopAbandonsARunAndRunsRepeat) {
  const Params p = coin(1, 3, "random");
  EXPECT_FALSE(play_run(p, 0, [] { return true; }).has_value());
  const auto a = play_run(p, 0);
  const auto b = play_run(p, 0);
  const auto c = play_run(p, 1);
  ASSERT_TRUE(a && b && c);
  double diff = 0;
  for (int e = 0; e < 3; ++e) {
    EXPECT_EQ(a->episodes[e].ret, b->episodes[e].ret);
    diff += std::fabs(a->episodes[e].ret - c->episodes[e].ret);
  }
  // Runs 0 and 1 have independent seeds: 30 fair +/-1 flips agreeing everywhere has p = 2^-30.
  EXPECT_GT(diff, 0.0);
}

TEST(ExperimentRunner, RejectsUnwritableFolderBeforeWork) {
  TempDir tmp;
  std::ofstream(tmp / "a-file") << "x";
  const fs::path out = tmp / "a-file" / "sub";
  expect_invalid([&] { (void)run_experiments({spec_of(coin(2, 2), out)}, quiet()); },
                 "cannot write to the output folder");
  // A value only the domain's factory rejects (an even height) fails in prepare(), before the
  // folder is created.
  Params p = resolve_params("collision-avoidance", "fba-pomcp",
                            {{"runs", "2"}, {"episodes", "2"}, {"ca_height", "6"}});
  expect_invalid([&] { (void)run_experiments({spec_of(p, tmp / "never")}, quiet()); }, "");
  EXPECT_FALSE(fs::exists(tmp / "never"));
}

// --- plot and reproduce -----------------------------------------------------------------------

bool have_gnuplot() {
  try {
    (void)find_gnuplot();
    return true;
  } catch (const InvalidArgument&) {
    return false;
  }
}

bool is_png(const fs::path& path) { return slurp(path).rfind("\x89PNG\r\n\x1a\n", 0) == 0; }

TEST(ExperimentPlot, LearningCurvesAndTable) {
  expect_invalid([] { (void)find_gnuplot("/nonexistent/gnuplot"); }, "gnuplot-nox");
  if (!have_gnuplot()) GTEST_SKIP() << "gnuplot is not installed";
  TempDir tmp;
  (void)run_experiments({spec_of(coin(3, 20, "random"), tmp / "r" / "random"),
                         spec_of(coin(3, 20, "bayes-coin"), tmp / "r" / "bayes")},
                        quiet(2));
  PlotOptions options;
  options.inputs = {tmp / "r"};
  options.out = tmp / "fig" / "curves.png";
  options.moving_average = 3;
  const PlotOutcome outcome = plot_learning_curves(options);
  EXPECT_TRUE(is_png(tmp / "fig" / "curves.png"));
  ASSERT_EQ(outcome.rows.size(), 2u);
  EXPECT_EQ(outcome.rows[0].window, 2);
  EXPECT_EQ(outcome.rows[0].runs, 3);
  EXPECT_EQ(slurp(tmp / "fig" / "curves.txt"), outcome.table);
  EXPECT_NE(outcome.table.find("| coin | random | 3 | 20 |"), std::string::npos) << outcome.table;
  EXPECT_TRUE(fs::exists(tmp / "fig" / "curves.gp"));
  options.out = tmp / "fig" / "curves.svg";
  expect_invalid([&] { (void)plot_learning_curves(options); }, ".png");
}

// A tiny Factored Tiger experiment that reinvigorates often (threshold -1): one record line per
// reinvigoration, in the run files and the folder's file, kept by a resume, and plotted.
TEST(ExperimentDiagnostics, ReinvigorationRecordsResumeAndPlot) {
  TempDir tmp;
  const Params p = resolve_params("factored-tiger", "fba-pomcp",
                                  {{"runs", "2"},
                                   {"episodes", "4"},
                                   {"horizon", "6"},
                                   {"particles", "8"},
                                   {"simulations", "8"},
                                   {"threshold", "-1"},
                                   {"mcmc_chains", "2"},
                                   {"seed", "5"}});
  const fs::path out = tmp / "ft";
  (void)run_experiments({spec_of(p, out)}, quiet(2));
  const std::string text = slurp(out / "reinvigorations.jsonl");
  EXPECT_EQ(text,
            slurp(run_reinvigorations_file(out, 0)) + slurp(run_reinvigorations_file(out, 1)));
  std::int64_t successful = 0;
  {
    std::istringstream episodes(slurp(out / "episodes.jsonl"));
    std::string line;
    while (std::getline(episodes, line))
      successful += nlohmann::json::parse(line)["reinvigorations"].get<std::int64_t>();
  }
  ASSERT_GT(successful, 0);
  std::istringstream lines(text);
  std::string line;
  std::int64_t ok = 0, previous_run = 0;
  while (std::getline(lines, line)) {
    const auto j = nlohmann::json::parse(line);
    for (const char* key : {"run",
                            "episode",
                            "step",
                            "agent",
                            "status",
                            "history_episodes",
                            "history_steps",
                            "chains",
                            "warm_chains",
                            "resampled_chains",
                            "iterations",
                            "recorded_iterations",
                            "episodes_drawn",
                            "ffbs_failures",
                            "graph_proposed",
                            "graph_accepted",
                            "graph_acceptance",
                            "symmetry_proposed",
                            "symmetry_accepted",
                            "symmetry_acceptance",
                            "mean_log_likelihood",
                            "rhat_log_likelihood",
                            "ess_log_likelihood",
                            "nodes"})
      EXPECT_TRUE(j.contains(key)) << key;
    EXPECT_GE(j["run"].get<std::int64_t>(), previous_run);  // by run
    previous_run = j["run"].get<std::int64_t>();
    EXPECT_LT(j["episode"].get<std::int64_t>(), 4);
    EXPECT_GE(j["step"].get<int>(), 1);
    EXPECT_EQ(j["history_episodes"].get<std::int64_t>(), j["episode"].get<std::int64_t>() + 1);
    if (j["status"] != "impossible") ++ok;
    ASSERT_EQ(j["nodes"].size(), 1u);  // hear under listen, the only learned node
    const auto& node = j["nodes"][0];
    EXPECT_EQ(node["candidates"].size(), 8u);  // the tiger and 7 features
    double total = 0.0;
    for (const auto& set : node["parent_sets"]) total += set["share"].get<double>();
    EXPECT_NEAR(total, 1.0, 1e-9);
  }
  EXPECT_EQ(ok, successful);
  // A resume after losing a run plays it again: the same records.
  fs::remove(run_file(out, 1));
  fs::remove(run_reinvigorations_file(out, 1));
  ExecutionOptions resume = quiet(2);
  resume.resume = true;
  (void)run_experiments({spec_of(p, out)}, resume);
  EXPECT_EQ(slurp(out / "reinvigorations.jsonl"), text);

  if (!have_gnuplot()) GTEST_SKIP() << "gnuplot is not installed";
  PlotOptions options;
  options.inputs = {out};
  options.out = tmp / "fig" / "edges.png";
  const DiagnosticsOutcome plotted = plot_diagnostics(options);
  EXPECT_TRUE(is_png(tmp / "fig" / "edges.png"));
  ASSERT_EQ(plotted.rows.size(), 8u);
  EXPECT_EQ(plotted.rows[0].last.n, 2);  // both runs reinvigorated
  double share = 0.0;
  for (const auto& row : plotted.rows) {
    EXPECT_GE(row.last.mean, 0.0);
    EXPECT_LE(row.last.mean, 1.0);
    share += row.last.mean;
  }
  EXPECT_GT(share, 0.0);
  EXPECT_EQ(slurp(tmp / "fig" / "edges.txt"), plotted.table);
  // Experiments without records are refused.
  (void)run_experiments({spec_of(coin(1, 2), tmp / "coin")}, quiet());
  options.inputs = {tmp / "coin"};
  expect_invalid([&] { (void)plot_diagnostics(options); }, "no reinvigoration");
}

TEST(ExperimentReproduce, SelftestWholeAndShardedAgree) {
  if (!have_gnuplot()) GTEST_SKIP() << "gnuplot is not installed";
  TempDir tmp;
  ReproduceOptions options;
  options.figure = "selftest";
  options.preset = "quick";
  options.out = tmp / "whole";
  options.overrides = {{"runs", "3"}, {"episodes", "4"}};
  options.execution = quiet(2);
  const ReproduceOutcome whole = reproduce(options);
  ASSERT_TRUE(whole.plot.has_value());
  EXPECT_EQ(whole.batch.experiments.size(), 2u);
  EXPECT_TRUE(is_png(tmp / "whole" / "figureselftest.png"));
  EXPECT_TRUE(fs::exists(tmp / "whole" / "figureselftest.txt"));
  // Again: everything is finished, so nothing runs and the figure is redrawn.
  const ReproduceOutcome again = reproduce(options);
  EXPECT_EQ(again.batch.experiments[0].runs_resumed, 3);

  options.out = tmp / "sharded";
  for (std::int64_t i = 1; i <= 2; ++i) {
    options.shard = Shard{i, 2};
    const ReproduceOutcome part = reproduce(options);
    EXPECT_FALSE(part.plot.has_value());
  }
  EXPECT_TRUE(fs::exists(tmp / "sharded" / "coin" / "random" / "shard-2-of-2" / "config.json"));
  options.shard.reset();
  options.execution.run_limit = 1;  // must not be needed: every run comes from the shards
  const ReproduceOutcome gathered = reproduce(options);
  EXPECT_FALSE(gathered.batch.limited);
  ASSERT_TRUE(gathered.plot.has_value());
  for (const char* agent : {"random", "bayes-coin"}) {
    const fs::path a = tmp / "whole" / "coin" / agent;
    const fs::path b = tmp / "sharded" / "coin" / agent;
    EXPECT_EQ(slurp(a / "summary.csv"), slurp(b / "summary.csv")) << agent;
    EXPECT_EQ(without_timing(slurp(a / "episodes.jsonl")),
              without_timing(slurp(b / "episodes.jsonl")));
  }
  EXPECT_EQ(whole.plot->table, gathered.plot->table);
  options.preset = "enormous";
  expect_invalid([&] { (void)reproduce(options); }, "--preset");
}

}  // namespace
}  // namespace fbrl::apps::experiment
