// The experiment runner's guarantees, through its library: one writer per folder, model files
// pinned by content (resume and merge), folders written before files were pinned, booleans as
// one documented set, the shared atomic writer.
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atomic_file.hpp"
#include "experiment/params.hpp"
#include "experiment/results.hpp"
#include "experiment/runner.hpp"
#include "experiment_test_support.hpp"
#include "fbrl/bn/error.hpp"

namespace fbrl::apps::experiment {
namespace {

using fbrl::testing::slurp;
using fbrl::testing::TempDir;

ExecutionOptions quiet() {
  ExecutionOptions o;
  o.threads = 1;
  o.progress = false;
  return o;
}

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

// Tiger in Cassandra's format, `listen` observation rows varying (the parameters do not).
std::string tiger(const std::string& listen = "0.85 0.15\n0.15 0.85") {
  return "discount: 0.9\nvalues: reward\nstates: tl tr\nactions: listen open-left open-right\n"
         "observations: tl tr\nT:listen\nidentity\nT:open-left\nuniform\nT:open-right\nuniform\n"
         "O:listen\n" +
         listen +
         "\nO:open-left\nuniform\nO:open-right\nuniform\nR:listen : * : * : * -1\n"
         "R:open-left : tl : * : * -100\nR:open-left : tr : * : * 10\n"
         "R:open-right : tl : * : * 10\nR:open-right : tr : * : * -100\n";
}

ExperimentSpec spec_of(const Params& p, const fs::path& out, Shard shard = {}) {
  ExperimentSpec s;
  s.params = p;
  s.out = out;
  s.shard = shard;
  return s;
}

TEST(Reliability, MergeComparesTheHashesOfTheModelFiles) {
  TempDir tmp;
  const fs::path model = tmp / "tiger.pomdp";
  std::ofstream(model) << tiger();
  const Params p = resolve_params(model.string(), "pomcp",
                                  {{"runs", "2"},
                                   {"episodes", "1"},
                                   {"simulations", "8"},
                                   {"particles", "8"},
                                   {"horizon", "3"}});
  (void)run_experiments({spec_of(p, tmp / "s1", {1, 2})}, quiet());
  // The second shard ran on another content of the same file (same parameters).
  std::ofstream(model) << tiger("0.8 0.2\n0.2 0.8");
  (void)run_experiments({spec_of(p, tmp / "s2", {2, 2})}, quiet());
  const std::string why = error_of([&] {
    (void)merge_experiments({tmp / "s1", tmp / "s2"}, tmp / "merged");
  });
  EXPECT_NE(why.find("the file '" + model.string() + "' (domain) has changed between"),
            std::string::npos)
      << why;
  EXPECT_FALSE(fs::exists(tmp / "merged" / "config.json"));
  // Shards of one content merge, and the merged folder keeps the pin.
  (void)run_experiments({spec_of(p, tmp / "s1b", {1, 2})}, quiet());
  const ExperimentOutcome merged = merge_experiments({tmp / "s1b", tmp / "s2"}, tmp / "merged");
  EXPECT_TRUE(merged.complete());
  const auto config = nlohmann::ordered_json::parse(slurp(tmp / "merged" / "config.json"));
  EXPECT_EQ(config["inputs"]["domain"]["fnv1a64"], content_hash(tiger("0.8 0.2\n0.2 0.8")));
}

TEST(Reliability, AFolderWrittenBeforeFilesWerePinnedStillResumes) {
  TempDir tmp;
  const fs::path model = tmp / "tiger.pomdp";
  std::ofstream(model) << tiger();
  const Params p = resolve_params(model.string(), "pomcp",
                                  {{"runs", "2"},
                                   {"episodes", "1"},
                                   {"simulations", "8"},
                                   {"particles", "8"},
                                   {"horizon", "3"}});
  ExecutionOptions limited = quiet();
  limited.run_limit = 1;
  const fs::path out = tmp / "old";
  (void)run_experiments({spec_of(p, out)}, limited);
  auto config = nlohmann::ordered_json::parse(slurp(out / "config.json"));
  ASSERT_TRUE(config.contains("inputs"));
  ExecutionOptions resume = quiet();
  resume.resume = true;
  std::ofstream(model) << tiger("0.8 0.2\n0.2 0.8");
  EXPECT_NE(error_of([&] {
              (void)run_experiments({spec_of(p, out)}, resume);
            }).find("has changed since the experiment started"),
            std::string::npos);
  // Without the hash (as an older fbrl wrote it), the folder is accepted.
  config.erase("inputs");
  std::ofstream(out / "config.json") << config.dump(2);
  EXPECT_TRUE(run_experiments({spec_of(p, out)}, resume).experiments[0].complete());
}

TEST(Reliability, BooleansAreOneDocumentedSetInAnyCase) {
  const Overrides base = {{"runs", "1"}, {"episodes", "1"}};
  for (const std::string yes : {"true", "TRUE", "Yes", "on", "ON", "1"}) {
    Overrides o = base;
    o["tree_reuse"] = yes;
    EXPECT_TRUE(resolve_params("tiger", "pomcp", o).tree_reuse) << yes;
  }
  for (const std::string no : {"false", "False", "NO", "off", "0"}) {
    Overrides o = base;
    o["tree_reuse"] = no;
    EXPECT_FALSE(resolve_params("tiger", "pomcp", o).tree_reuse) << no;
  }
  for (const std::string bad : {"maybe", "2", "", "y"}) {
    Overrides o = base;
    o["tree_reuse"] = bad;
    EXPECT_NE(error_of([&] {
                (void)resolve_params("tiger", "pomcp", o);
              }).find("expected true or false (or yes/no, on/off, 1/0; any case)"),
              std::string::npos)
        << bad;
  }
}

TEST(Reliability, AtomicFileLeavesNothingWhenNotCommitted) {
  TempDir tmp;
  const fs::path target = tmp / "out.txt";
  std::ofstream(target) << "before";
  {
    AtomicFile file(target);
    file.write(std::string(200000, 'x'));  // past the buffer: the temporary file holds data
  }
  EXPECT_EQ(slurp(target), "before");
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(tmp.path())) ++entries;
  EXPECT_EQ(entries, 1u);
  write_file_atomically(target, "after");
  EXPECT_EQ(slurp(target), "after");
  EXPECT_NE(error_of([&] { write_file_atomically(tmp.path(), "x"); }).find("is a directory"),
            std::string::npos);
}

TEST(Reliability, SizeLimitIsCheckedBeforeAnything) {
  TempDir tmp;
  const Params p = resolve_params("coin", "random", {{"runs", "2"}, {"episodes", "3"}});
  ExecutionOptions o = quiet();
  o.max_total_episodes = 5;
  EXPECT_NE(error_of([&] {
              (void)run_experiments({spec_of(p, tmp / "out")}, o);
            }).find("--runs 2 x --episodes 3 = 6 episodes, over the limit of 5"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(tmp / "out"));
  o.max_total_episodes = 6;
  EXPECT_TRUE(run_experiments({spec_of(p, tmp / "out")}, o).experiments[0].complete());
}

}  // namespace
}  // namespace fbrl::apps::experiment
