// The experiment commands through the built `fbrl` binary: exit codes, the one-line errors, the
// closing line, resuming from the command line, and a real SIGINT.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "cli_test_support.hpp"
#include "experiment_test_support.hpp"

namespace fbrl::testing {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> tiny(const fs::path& out) {
  return {"run", "--domain",   "coin", "--agent", "bayes-coin", "--runs",
          "2",   "--episodes", "3",    "--quiet", "--out",      out.string()};
}

TEST(ExperimentCli, RunWritesFilesAndOneClosingLine) {
  TempDir tmp;
  const Result r = fbrl(tiny(tmp / "out"), tmp.path());
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(count_lines(r.out), 1u) << r.out;
  EXPECT_NE(r.out.find("coin / bayes-coin: mean return"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("95% CI ["), std::string::npos) << r.out;
  EXPECT_EQ(count_lines(slurp(tmp / "out" / "episodes.jsonl")), 6u);
  EXPECT_EQ(count_lines(slurp(tmp / "out" / "summary.csv")), 4u);
}

TEST(ExperimentCli, BadInputIsOneLineAndExitTwoBeforeAnyWork) {
  TempDir tmp;
  std::ofstream(tmp / "a-file") << "x";
  const std::string out = (tmp / "never").string();
  const std::vector<std::string> base = {"run",    "--domain", "coin",       "--agent", "random",
                                         "--runs", "2",        "--episodes", "2",       "--out"};
  auto with = [&](std::vector<std::string> extra, std::string dir = "") {
    std::vector<std::string> args = base;
    args.push_back(dir.empty() ? out : dir);
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  };
  const std::vector<std::vector<std::string>> cases = {
      with({"--particles", "-5"}),
      with({"--discount", "0"}),
      with({"--discount", "1.5"}),
      with({"--threshold", "0"}),
      with({"--threshold", "7"}),
      with({"--no-such-option", "1"}),
      with({"--shard", "3/2"}),
      with({"--grid-size", "5"}),
      with({"--threads", "-1"}),
      with({}, (tmp / "a-file" / "sub").string()),
      {"run", "--domain", "nowhere", "--agent", "random", "--runs", "1", "--episodes", "1", "--out",
       out},
      {"run", "--domain", "coin", "--agent", "nobody", "--runs", "1", "--episodes", "1", "--out",
       out},
      {"run", "--domain", "collision-avoidance", "--agent", "fba-pomcp", "--ca-height", "6",
       "--runs", "1", "--episodes", "1", "--out", out},
      {"run", "--domain", "coin", "--agent", "random", "--episodes", "1", "--out", out},
      {"run", "--domain", "factored-tiger", "--agent", "fba-pomcp", "--mcmc-episodes", "1",
       "--runs", "1", "--episodes", "1", "--out", out},
      {"merge", (tmp / "nothing").string(), "--out", out},
      {"plot", (tmp / "nothing").string(), "--out", (tmp / "x.png").string()},
      {"reproduce", "--figure", "7", "--out", out},
      {"reproduce", "--figure", "selftest", "--partition", "short", "--out", out},
      {"run", "--domain", "coin", "--agent", "fba-pomcp", "--runs", "1", "--episodes", "1", "--out",
       out},
      with({"--max-total-episodes", "3"}),
  };
  // --dry-run makes the same checks: every `run` case again with it.
  std::vector<std::vector<std::string>> all = cases;
  for (auto args : cases)
    if (args.front() == "run") {
      args.push_back("--dry-run");
      all.push_back(args);
    }
  for (const auto& args : all) {
    std::string shown;
    for (const auto& a : args) shown += " " + a;
    const Result r = fbrl(args, tmp.path());
    EXPECT_EQ(r.status, 2) << shown << "\n" << r.err;
    EXPECT_EQ(count_lines(r.err), 1u) << shown << "\n" << r.err;
    EXPECT_EQ(r.err.rfind("fbrl: error: ", 0), 0u) << shown << "\n" << r.err;
    EXPECT_TRUE(r.out.empty()) << shown;
    EXPECT_FALSE(fs::exists(out)) << shown;
  }
}

TEST(ExperimentCli, ResumeFromTheCommandLine) {
  TempDir tmp;
  std::vector<std::string> args = tiny(tmp / "ref");
  ASSERT_EQ(fbrl(args, tmp.path()).status, 0);
  args = tiny(tmp / "out");
  args.insert(args.end(), {"--run-limit", "1"});
  Result r = fbrl(args, tmp.path());
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("--resume"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("1 of 2 runs"), std::string::npos) << r.out;
  r = fbrl(tiny(tmp / "out"), tmp.path());  // without --resume: refused
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--resume"), std::string::npos) << r.err;
  std::vector<std::string> dry = tiny(tmp / "out");
  dry.push_back("--dry-run");
  expect_one_line_error(fbrl(dry, tmp.path()), "pass --resume", "dry run, no --resume");
  for (const bool dry_run : {false, true}) {
    std::vector<std::string> again = {"run", "--resume", "--particles",
                                      "5",   "--out",    (tmp / "out").string()};
    if (dry_run) again.push_back("--dry-run");
    expect_one_line_error(fbrl(again, tmp.path()), "'particles'", "resume, other parameter");
  }
  r = fbrl({"run", "--resume", "--quiet", "--out", (tmp / "out").string()}, tmp.path());
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(slurp(tmp / "ref" / "summary.csv"), slurp(tmp / "out" / "summary.csv"));
  EXPECT_EQ(without_timing(slurp(tmp / "ref" / "episodes.jsonl")),
            without_timing(slurp(tmp / "out" / "episodes.jsonl")));
  // A finished experiment given more runs by a resume: the files of one started with three.
  args = tiny(tmp / "ref3");
  args[6] = "3";
  ASSERT_EQ(args[5], "--runs");
  ASSERT_EQ(fbrl(args, tmp.path()).status, 0);
  expect_one_line_error(
      fbrl({"run", "--resume", "--runs", "1", "--out", (tmp / "out").string()}, tmp.path()),
      "it holds an experiment of 2 runs, not 1", "resume, fewer runs");
  r = fbrl({"run", "--resume", "--runs", "3", "--quiet", "--out", (tmp / "out").string()},
           tmp.path());
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("over 3 runs"), std::string::npos) << r.out;
  EXPECT_EQ(slurp(tmp / "ref3" / "summary.csv"), slurp(tmp / "out" / "summary.csv"));
  EXPECT_EQ(without_timing(slurp(tmp / "ref3" / "episodes.jsonl")),
            without_timing(slurp(tmp / "out" / "episodes.jsonl")));
}

TEST(ExperimentCli, ReproduceHintRepeatsTheSelectionAndOverrides) {
  TempDir tmp;
  const std::string out = (tmp / "fig").string();
  Result r = fbrl({"reproduce", "--figure", "selftest", "--agents", "random", "--episodes", "3",
                   "--run-limit", "1", "--quiet", "--out", out},
                  tmp.path());
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string marker = "continue with fbrl ";
  const auto at = r.err.find(marker);
  ASSERT_NE(at, std::string::npos) << r.err;
  const std::string hint =
      r.err.substr(at + marker.size(), r.err.find('\n', at) - at - marker.size());
  EXPECT_NE(hint.find("--agents random"), std::string::npos) << hint;
  EXPECT_NE(hint.find("--episodes 3"), std::string::npos) << hint;
  // The hint, run as it stands (its words hold no quotes here), finishes the figure.
  std::vector<std::string> words;
  for (std::size_t b = 0; b < hint.size();) {
    const std::size_t e = std::min(hint.find(' ', b), hint.size());
    words.push_back(hint.substr(b, e - b));
    b = e + 1;
  }
  words.push_back("--quiet");
  r = fbrl(words, tmp.path());
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(fs::path(out) / "figureselftest.png")) << r.err;
}

// `reproduce --slurm` with a stand-in for sbatch that records its arguments and prints job ids;
// the scripts it writes are then run here the way Slurm would run them (the real cluster is
// tests/slurm).
TEST(ExperimentCli, ReproduceSlurmWritesAndSubmitsTheArrayAndTheMerge) {
  TempDir tmp;
  const fs::path sbatch = tmp / "sbatch";
  std::ofstream(sbatch) << "#!/bin/bash\n"
                           "n=$(( $(cat \"$0.count\" 2>/dev/null || echo 100) + 1 ))\n"
                           "echo $n > \"$0.count\"\n"
                           "echo \"$*\" >> \"$0.log\"\n"
                           "echo \"$n;testcluster\"\n";
  fs::permissions(sbatch, fs::perms::owner_all);
  const fs::path out = tmp / "fig";
  const std::vector<std::string> submit = {
      "reproduce",  "--slurm", "--figure", "selftest",   "--agents",     "random,bayes-coin",
      "--episodes", "4",       "--out",    out.string(), "--array-size", "3",
      "--time",     "1:00:00", "--mem",    "1G",         "--sbatch",     sbatch.string()};
  Result r = fbrl(submit, tmp.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("submitted array job 101: 3 of 3 shards (tasks 1-3)"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("submitted merge job 102"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("squeue -j 101,102"), std::string::npos) << r.out;
  const fs::path array = out / "slurm" / "array.sh";
  const fs::path merge = out / "slurm" / "merge.sh";
  EXPECT_EQ(slurp(tmp / "sbatch.log"),
            "--parsable --array=1-3 " + array.string() +
                "\n--parsable --dependency=afterok:101 --kill-on-invalid-dep=yes " +
                merge.string() + "\n");
  const std::string script = slurp(array);
  EXPECT_NE(script.find("#SBATCH --time=1:00:00\n"), std::string::npos) << script;
  EXPECT_NE(script.find("#SBATCH --mem=1G\n"), std::string::npos) << script;
  EXPECT_NE(script.find("--shard \"${SLURM_ARRAY_TASK_ID}/3\""), std::string::npos) << script;
  EXPECT_NE(script.find("--episodes 4"), std::string::npos) << script;

  // Tasks 1 and 3 run; the resubmission then asks for task 2 only.
  for (int task : {1, 3}) {
    const std::string run = "cd " + tmp.path().string() +
                            " && SLURM_ARRAY_TASK_ID=" + std::to_string(task) +
                            " SLURM_CPUS_PER_TASK=1 bash " + array.string() + " >/dev/null 2>&1";
    ASSERT_EQ(std::system(run.c_str()), 0) << run;
  }
  EXPECT_NE(std::system(("bash " + merge.string() + " >/dev/null 2>&1").c_str()), 0)
      << "the merge must refuse the missing shard 2/3";
  r = fbrl(submit, tmp.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("submitted array job 103: 1 of 3 shards (tasks 2)"), std::string::npos)
      << r.out;
  const std::string task2 = "SLURM_ARRAY_TASK_ID=2 bash " + array.string() + " >/dev/null 2>&1";
  ASSERT_EQ(std::system(task2.c_str()), 0);
  ASSERT_EQ(std::system(("bash " + merge.string() + " >/dev/null 2>&1").c_str()), 0);
  EXPECT_TRUE(fs::exists(out / "figureselftest.png"));
  // The same as one local run.
  r = fbrl({"reproduce", "--figure", "selftest", "--agents", "random,bayes-coin", "--episodes", "4",
            "--quiet", "--out", (tmp / "local").string()},
           tmp.path());
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* agent : {"random", "bayes-coin"}) {
    const fs::path a = tmp / "local" / "coin" / agent;
    const fs::path b = out / "coin" / agent;
    EXPECT_EQ(without_timing(slurp(a / "episodes.jsonl")),
              without_timing(slurp(b / "episodes.jsonl")));
    EXPECT_EQ(slurp(a / "summary.csv"), slurp(b / "summary.csv"));
  }
  // Everything complete: only a merge job.
  r = fbrl(submit, tmp.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("every one of the 3 shards is complete; submitted merge job 105"),
            std::string::npos)
      << r.out;
  // Bad Slurm options are refused before anything is submitted.
  std::vector<std::string> bad = submit;
  bad.insert(bad.end(), {"--shard", "1/2"});
  r = fbrl(bad, tmp.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--shard"), std::string::npos) << r.err;
  bad = submit;
  bad.insert(bad.end(), {"--cpus-per-task", "0"});
  r = fbrl(bad, tmp.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--cpus-per-task"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(tmp / "sbatch.count"), "105\n");
}

TEST(ExperimentCli, SigintKeepsFinishedRunsAndResumes) {
  TempDir tmp;
  const fs::path out = tmp / "long";
  const pid_t pid =
      spawn_fbrl({"run", "--domain", "coin", "--agent", "random", "--runs", "1000000", "--episodes",
                  "200", "--threads", "1", "--max-total-episodes", "1e9", "--out", out.string()},
                 tmp.path());
  // Wait (up to a minute) until a run has finished, then interrupt.
  for (int i = 0; i < 6000 && !fs::exists(out / "runs" / "run-000000.jsonl"); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_EQ(kill(pid, SIGINT), 0);
  const Result r = wait_fbrl(pid, tmp.path());
  EXPECT_EQ(r.status, 130) << r.err;
  EXPECT_NE(r.err.find("interrupted"), std::string::npos) << r.err;
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(out / "runs")) {
    EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << e.path();
    ++files;
  }
  EXPECT_GE(files, 1u);
  EXPECT_EQ(count_lines(slurp(out / "episodes.jsonl")), files * 200);
  const Result more =
      fbrl({"run", "--resume", "--run-limit", "1", "--quiet", "--out", out.string()}, tmp.path());
  EXPECT_EQ(more.status, 0) << more.err;
  EXPECT_EQ(count_lines(slurp(out / "episodes.jsonl")), (files + 1) * 200);
}

}  // namespace
}  // namespace fbrl::testing
