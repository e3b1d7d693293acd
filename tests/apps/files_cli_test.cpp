// Every file in and out of `fbrl`, through the built binary: PomdpX domains, prior files and
// their mean models pinned on --resume; outputs that are FIFOs, devices or symbolic links; and
// `export` writing both of its files or neither.
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_test_support.hpp"
#include "experiment_test_support.hpp"

namespace fbrl::testing {
namespace {

namespace fs = std::filesystem;

void write(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

fs::path io(const TempDir& tmp, const std::string& name) {
  fs::create_directories(tmp / name);
  return tmp / name;
}

std::size_t entries_in(const fs::path& dir) {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::recursive_directory_iterator(dir)) ++n;
  return n;
}

// `fbrl export --domain tiger` with the listening accuracy given, to `path`.
void export_tiger(const fs::path& path, const std::string& accuracy, const fs::path& d,
                  const fs::path& prior_out = {}) {
  std::vector<std::string> args = {"export", "--domain", "tiger",      "--tiger-listen-accuracy",
                                   accuracy, "--out",    path.string()};
  if (!prior_out.empty()) {
    args.push_back("--prior-out");
    args.push_back(prior_out.string());
  }
  const Result r = fbrl(args, d);
  ASSERT_EQ(r.status, 0) << r.err;
}

// --- pinned PomdpX domains and prior files ------------------------------------------------------

TEST(FilesCli, PomdpxDomainPriorAndMeanModelArePinnedOnResume) {
  TempDir tmp;
  const fs::path work = io(tmp, "work");
  const fs::path elsewhere = io(tmp, "elsewhere");
  const fs::path d = io(tmp, "io");
  export_tiger(work / "tiger.pomdpx", "0.85", d, work / "exported.json");
  export_tiger(work / "mean.pomdpx", "0.7", d);
  auto prior = nlohmann::ordered_json::parse(slurp(work / "exported.json"));
  prior["mean_model"] = "mean.pomdpx";  // relative to the prior file's folder
  write(work / "prior.json", prior.dump(2));
  // The same names in another folder, with another model: a resume from there must not use them.
  export_tiger(elsewhere / "tiger.pomdpx", "0.5", d, elsewhere / "prior.json");
  const fs::path out = tmp / "exp";
  Result r = fbrl({"run",        "--domain",    "tiger.pomdpx",
                   "--agent",    "fba-pomcp",   "--prior",
                   "prior.json", "--runs",      "3",
                   "--episodes", "1",           "--simulations",
                   "8",          "--particles", "8",
                   "--horizon",  "3",           "--run-limit",
                   "1",          "--quiet",     "--out",
                   out.string()},
                  work, work);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto config = nlohmann::ordered_json::parse(slurp(out / "config.json"));
  const std::string domain = fs::absolute(work / "tiger.pomdpx").string();
  const std::string prior_path = fs::absolute(work / "prior.json").string();
  const std::string mean = (fs::absolute(work) / "mean.pomdpx").string();
  EXPECT_EQ(config["experiment"]["domain"], domain);
  EXPECT_EQ(config["experiment"]["prior"], prior_path);
  EXPECT_EQ(config["inputs"]["domain"]["path"], domain);
  EXPECT_EQ(config["inputs"]["prior"]["path"], prior_path);
  EXPECT_EQ(config["inputs"]["mean_model"]["path"], mean);
  for (const char* key : {"domain", "prior", "mean_model"})
    EXPECT_EQ(config["inputs"][key]["fnv1a64"].get<std::string>().size(), 16u) << key;
  const std::vector<std::string> resume = {"run",     "--resume", "--run-limit", "1",
                                           "--quiet", "--out",    out.string()};
  // From another folder: the files of the first folder, by their absolute paths.
  r = fbrl(resume, elsewhere, elsewhere);
  EXPECT_EQ(r.status, 0) << r.err;
  // Each file changed in place refuses the resume with one line naming it.
  const std::string tiger_text = slurp(work / "tiger.pomdpx");
  const std::string prior_text = slurp(work / "prior.json");
  const std::string mean_text = slurp(work / "mean.pomdpx");
  write(work / "tiger.pomdpx", slurp(elsewhere / "tiger.pomdpx"));
  expect_one_line_error(fbrl(resume, elsewhere, elsewhere), "'" + domain + "' (domain) has changed",
                        "changed domain");
  write(work / "tiger.pomdpx", tiger_text);
  write(work / "prior.json", prior_text + "\n");
  expect_one_line_error(fbrl(resume, elsewhere, elsewhere),
                        "'" + prior_path + "' (prior) has changed", "changed prior");
  write(work / "prior.json", prior_text);
  write(work / "mean.pomdpx", tiger_text);
  expect_one_line_error(fbrl(resume, elsewhere, elsewhere),
                        "'" + mean + "' (mean_model) has changed", "changed mean model");
  write(work / "mean.pomdpx", mean_text);
  // A moved file: the resume names the path it was pinned at.
  fs::rename(work / "tiger.pomdpx", work / "moved.pomdpx");
  expect_one_line_error(fbrl(resume, elsewhere, elsewhere), domain, "moved domain");
  fs::rename(work / "moved.pomdpx", work / "tiger.pomdpx");
  // The domain named again, by its relative path from its folder, is the same file.
  r = fbrl({"run", "--resume", "--domain", "tiger.pomdpx", "--quiet", "--out", out.string()}, work,
           work);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("3 runs"), std::string::npos) << r.out;
}

// --- outputs that are not regular files ---------------------------------------------------------

TEST(FilesCli, ExportAndBnSampleWriteThroughFifosAndLinks) {
  TempDir tmp;
  const fs::path d = io(tmp, "io");
  // A FIFO: the reader gets the whole file, and the FIFO stays a FIFO.
  const fs::path fifo = tmp / "pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // Our end, open for reading and writing without blocking: the export (a few KiB, within the
  // pipe's buffer) finds a reader, and a writer that replaced the FIFO leaves nothing to read.
  const int fd = ::open(fifo.c_str(), O_RDWR | O_NONBLOCK);
  ASSERT_GE(fd, 0);
  const Result piped = fbrl({"export", "--domain", "tiger", "--out", fifo.string()}, d);
  std::string received;
  char buf[4096];
  for (ssize_t n; (n = ::read(fd, buf, sizeof buf)) > 0;)
    received.append(buf, static_cast<std::size_t>(n));
  ::close(fd);
  EXPECT_EQ(piped.status, 0) << piped.err;
  EXPECT_NE(received.find("</pomdpx>"), std::string::npos);
  EXPECT_EQ(fs::status(fifo).type(), fs::file_type::fifo);
  // A symlink: the file it names is written, the link stays.
  write(tmp / "n.bif",
        "network n {}\nvariable a { type discrete [ 2 ] { x, y }; }\n"
        "probability ( a ) { table 0.3, 0.7; }\n");
  fs::create_directories(tmp / "data");
  write(tmp / "data" / "rows.csv", "old\n");
  fs::create_symlink(tmp / "data" / "rows.csv", tmp / "rows-link.csv");
  const Result sampled = fbrl({"bn", "sample", "--network", (tmp / "n.bif").string(), "--rows", "4",
                               "--output", (tmp / "rows-link.csv").string()},
                              d);
  EXPECT_EQ(sampled.status, 0) << sampled.err;
  EXPECT_TRUE(fs::is_symlink(tmp / "rows-link.csv"));
  EXPECT_EQ(count_lines(slurp(tmp / "data" / "rows.csv")), 5u);
  EXPECT_EQ(entries_in(tmp / "data"), 1u);
}

// The system's /dev/null and /dev/full: written to, never replaced (the test of the writer
// against device nodes of its own, which may be replaced without harm, is in
// atomic_file_test.cpp).
TEST(FilesCli, DevNullAndDevFullStayDevices) {
  TempDir tmp;
  const fs::path d = io(tmp, "io");
  // /dev/null takes it and stays the null device; /dev/full refuses it with one line.
  EXPECT_EQ(fbrl({"export", "--domain", "tiger", "--out", "/dev/null"}, d).status, 0);
  EXPECT_EQ(fs::status("/dev/null").type(), fs::file_type::character);
  if (!fs::exists("/dev/full")) return;
  expect_one_line_error(fbrl({"export", "--domain", "tiger", "--out", "/dev/full"}, d),
                        "cannot write '/dev/full': No space left on device", "/dev/full");
  EXPECT_EQ(fs::status("/dev/full").type(), fs::file_type::character);
  // A write error on the second file: the first one is not written either.
  const fs::path model = tmp / "m.pomdpx";
  expect_one_line_error(
      fbrl({"export", "--domain", "tiger", "--out", model.string(), "--prior-out", "/dev/full"}, d),
      "/dev/full", "prior to /dev/full");
  EXPECT_FALSE(fs::exists(model));
  EXPECT_EQ(fs::status("/dev/full").type(), fs::file_type::character);
}

// --- export: both files or neither --------------------------------------------------------------

TEST(FilesCli, ExportWritesBothFilesOrNeither) {
  TempDir tmp;
  const fs::path d = io(tmp, "io");
  const fs::path dir = io(tmp, "out");
  const std::string model = (dir / "m.pomdpx").string();
  const std::string prior = (dir / "m.json").string();
  // A domain refused (too large to tabulate): no file at all.
  expect_one_line_error(fbrl({"export", "--domain", "rocksample", "--out", model}, d), "",
                        "rocksample");
  EXPECT_EQ(entries_in(dir), 0u);
  // --out an existing folder: named, nothing written.
  fs::create_directories(dir / "sub");
  expect_one_line_error(
      fbrl({"export", "--domain", "tiger", "--out", (dir / "sub").string(), "--prior-out", prior},
           d),
      (dir / "sub").string() + "': it is a directory", "--out a folder");
  EXPECT_EQ(entries_in(dir), 1u);
  fs::remove(dir / "sub");
  // --prior-out into a folder that does not exist: neither file.
  expect_one_line_error(fbrl({"export", "--domain", "tiger", "--out", model, "--prior-out",
                              (dir / "none" / "p.json").string()},
                             d),
                        (dir / "none" / "p.json").string(), "--prior-out missing folder");
  EXPECT_EQ(entries_in(dir), 0u);
  // The same file twice.
  expect_one_line_error(
      fbrl({"export", "--domain", "tiger", "--out", model, "--prior-out", model}, d),
      "--out and --prior-out name the same file", "same file");
  EXPECT_EQ(entries_in(dir), 0u);
  // Both, finished.
  const Result r = fbrl({"export", "--domain", "tiger", "--out", model, "--prior-out", prior}, d);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(entries_in(dir), 2u);
  EXPECT_NE(slurp(model).find("</pomdpx>"), std::string::npos);
  EXPECT_NE(slurp(prior).find("\"nodes\""), std::string::npos);
}

// --- interrupted merges, failed starts
// ------------------------------------------------------------

// The shards i/2 of a coin experiment of `runs` runs, in tmp/s1 and tmp/s2.
void two_shards(const TempDir& tmp, const std::string& runs, const fs::path& d) {
  for (const std::string i : {"1", "2"}) {
    const Result r = fbrl(
        {"run", "--domain", "coin", "--agent", "random", "--runs", runs, "--episodes", "1",
         "--shard", i + "/2", "--threads", "1", "--quiet", "--out", (tmp / ("s" + i)).string()},
        d);
    ASSERT_EQ(r.status, 0) << r.err;
  }
}

std::size_t temporaries_in(const fs::path& dir) {
  std::size_t n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    n += e.path().filename().string().find(".tmp-") != std::string::npos;
  return n;
}

TEST(FilesCli, AnInterruptedMergeIsRedoneAndItsTemporariesRemoved) {
  TempDir tmp;
  const fs::path d = io(tmp, "io");
  two_shards(tmp, "6", d);
  const fs::path out = tmp / "merged";
  const std::vector<std::string> merge = {"merge", (tmp / "s1").string(), (tmp / "s2").string(),
                                          "--out", out.string()};
  ASSERT_EQ(fbrl(merge, d).status, 0);
  const std::string summary = slurp(out / "summary.csv");
  // What a merge killed (kill -9, a time limit) before its config.json leaves: run files, the
  // temporary files it was writing, no config.json.
  fs::remove(out / "config.json");
  fs::remove(out / "summary.csv");
  write(out / "runs" / (std::string("run-000003.jsonl.tmp-") + kDeadPid + "-0"), "half a fi");
  write(out / (std::string("summary.csv.tmp-") + kDeadPid + "-1"), "episode,ru");
  Result r = fbrl(merge, d);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(out / "config.json"));
  EXPECT_EQ(slurp(out / "summary.csv"), summary);
  EXPECT_EQ(temporaries_in(out), 0u);
  // Anything else in --out is refused, named.
  write(out / "notes.txt", "mine");
  expect_one_line_error(fbrl(merge, d), "holds 'notes.txt'", "unrelated file in --out");
  fs::remove(out / "notes.txt");
  // Run files of another experiment, without config.json, are refused too.
  fs::remove(out / "config.json");
  write(out / "runs" / "run-000099.jsonl", "{}\n");
  expect_one_line_error(fbrl(merge, d), "already holds other runs", "other runs in --out");
}

TEST(FilesCli, MergeStopsCleanlyOnSigtermAndIsFinishedByTheSameMerge) {
  TempDir tmp;
  const fs::path d = io(tmp, "io");
  two_shards(tmp, "300", d);
  const fs::path out = tmp / "merged";
  const std::vector<std::string> merge = {"merge", (tmp / "s1").string(), (tmp / "s2").string(),
                                          "--out", out.string()};
  const pid_t pid = spawn_fbrl(merge, io(tmp, "m"));
  // Stopped as soon as it writes run files, then SIGTERM, then continued: the signal arrives
  // inside the loop over the 300 run files (unless it had already finished, which is accepted).
  bool started = false;
  for (int i = 0; i < 600000 && !started; ++i) {
    std::error_code ec;
    started = fs::exists(out / "runs", ec) && !fs::is_empty(out / "runs", ec);
    if (!started) std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
  ASSERT_TRUE(started);
  kill(pid, SIGSTOP);
  kill(pid, SIGTERM);
  kill(pid, SIGCONT);
  const Result stopped = wait_fbrl(pid, tmp / "m");
  if (stopped.status != 0) {
    EXPECT_EQ(stopped.status, 130) << stopped.err;
    EXPECT_NE(stopped.err.find("run the same merge again"), std::string::npos) << stopped.err;
    EXPECT_FALSE(fs::exists(out / "config.json"));
  }
  EXPECT_EQ(temporaries_in(out), 0u);
  const Result r = fbrl(merge, d);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("300 runs"), std::string::npos) << r.out;
}

TEST(FilesCli, AFolderWithoutAFinishedRunDoesNotBlockANewStart) {
  TempDir tmp;
  const fs::path d = io(tmp, "io");
  const fs::path out = tmp / "exp";
  // What a start that failed after writing config.json leaves: config.json, empty aggregates.
  ASSERT_EQ(fbrl({"run", "--domain", "coin", "--agent", "random", "--runs", "2", "--episodes", "1",
                  "--quiet", "--out", out.string()},
                 d)
                .status,
            0);
  fs::remove_all(out / "runs");
  // The corrected command, another experiment, starts there.
  Result r = fbrl({"run", "--domain", "coin", "--agent", "random", "--runs", "3", "--episodes", "2",
                   "--quiet", "--out", out.string()},
                  d);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(count_lines(slurp(out / "episodes.jsonl")), 6u);
  // A resume of such a folder with a changed parameter too.
  fs::remove_all(out / "runs");
  r = fbrl({"run", "--resume", "--runs", "4", "--quiet", "--out", out.string()}, d);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(count_lines(slurp(out / "episodes.jsonl")), 8u);
  // Once a run has finished, the folder is an experiment again.
  expect_one_line_error(fbrl({"run", "--domain", "coin", "--agent", "random", "--runs", "3",
                              "--episodes", "2", "--quiet", "--out", out.string()},
                             d),
                        "already holds an experiment", "finished runs");
}

// --- memory estimated before it is spent ---------------------------------------------------------

TEST(FilesCli, ConfigurationsThatExceedTheMemoryLimitAreRefusedBeforeAllocating) {
  TempDir tmp;
  const fs::path d = io(tmp, "io");
  const fs::path out = tmp / "exp";
  auto run = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = {"run", "--runs",        "1",     "--episodes",
                                     "1",   "--simulations", "10",    "--threads",
                                     "1",   "--quiet",       "--out", out.string()};
    args.insert(args.end(), extra.begin(), extra.end());
    return fbrl(args, d);
  };
  // Inside the documented range, but N^3 cells per table: refused under any machine's memory.
  expect_one_line_error(run({"--domain", "gridworld", "--agent", "pomcp", "--grid-size", "1000"}),
                        "--grid-size", "gridworld 1000");
  const Result big = run({"--domain", "gridworld", "--agent", "pomcp", "--grid-size", "1000"});
  EXPECT_NE(big.err.find("raise the limit with --max-memory"), std::string::npos) << big.err;
  EXPECT_NE(big.err.find("the experiment needs about "), std::string::npos) << big.err;
  // Under an explicit limit: ten million particles, the learned counts, BA-POMCP's flat model.
  expect_one_line_error(
      run({"--domain", "gridworld", "--agent", "pomcp", "--particles", "1e7", "--max-memory",
           "1G"}),
      "the belief's particles (--particles), over the limit of 1 GB (--max-memory)",
      "1e7 particles");
  expect_one_line_error(run({"--domain", "gridworld", "--agent", "fba-pomcp", "--grid-size", "100",
                             "--max-memory", "8G"}),
                        "their learned counts (the domain's size)", "fba-pomcp gridworld 100");
  expect_one_line_error(run({"--domain", "collision-avoidance", "--agent", "ba-pomcp", "--ca-width",
                             "1000", "--ca-height", "999", "--max-memory", "8G"}),
                        "BA-POMCP's flat model", "ba-pomcp collision avoidance 1000 x 999");
  // A malformed limit is named.
  expect_one_line_error(run({"--domain", "coin", "--agent", "random", "--max-memory", "abc"}),
                        "--max-memory 'abc'", "bad size");
  EXPECT_FALSE(fs::exists(out));
  // The same small configuration runs under a modest limit.
  const Result small = run(
      {"--domain", "gridworld", "--agent", "pomcp", "--particles", "100", "--max-memory", "1G"});
  EXPECT_EQ(small.status, 0) << small.err;
  // A learned node's table is bounded by its in-degree, not by every candidate parent at once:
  // 16 machines of SysAdmin would need 2^17 cells per node and action with all 16 candidates.
  fs::remove_all(out);
  const Result sysadmin =
      run({"--domain", "sysadmin", "--sa-machines", "16", "--agent", "fba-pomcp", "--particles",
           "10", "--horizon", "5", "--mcmc-state-sampler", "auto", "--max-memory", "1G"});
  EXPECT_EQ(sysadmin.status, 0) << sysadmin.err;
}

// --- messages that name the right thing
// -----------------------------------------------------------

TEST(FilesCli, MessagesNameTheFileTheNodeAndTheOption) {
  TempDir tmp;
  const fs::path d = io(tmp, "io");
  export_tiger(tmp / "tiger.pomdpx", "0.85", d, tmp / "prior.json");
  const auto prior = nlohmann::ordered_json::parse(slurp(tmp / "prior.json"));
  auto learn = [&](const fs::path& prior_path) {
    return fbrl(tiny_run_args(tmp / "tiger.pomdpx", "fba-pomcp", tmp / "never",
                              {"--prior", prior_path.string()}),
                d);
  };
  auto learn_with = [&](const std::string& name, const nlohmann::ordered_json& json) {
    write(tmp / name, json.dump(2));
    return learn(tmp / name);
  };
  // A folder given as the prior file, or as its mean model.
  fs::create_directories(tmp / "folder");
  expect_one_line_error(
      learn(tmp / "folder"),
      "cannot read the prior file '" + (tmp / "folder").string() + "': it is a directory",
      "--prior DIR");
  auto j = prior;
  j["mean_model"] = ".";
  expect_one_line_error(learn_with("dot.json", j), "is a directory, not a PomdpX file",
                        "mean_model .");
  // max_parents beyond any graph, a candidate twice, a PomdpX name for a node.
  j = prior;
  j["nodes"][0]["max_parents"] = 1000000000000LL;
  expect_one_line_error(learn_with("big.json", j),
                        "'max_parents' must be a whole number from 0 to 2 (the domain's other "
                        "nodes), not 1000000000000",
                        "max_parents 1e12");
  j = prior;
  j["nodes"][0]["candidates"] = {"tiger'", "tiger'"};
  expect_one_line_error(learn_with("twice.json", j), "'candidates' lists \"tiger'\" twice",
                        "duplicate candidate");
  j = prior;
  j["nodes"][0]["candidates"] = {"tiger_1"};
  expect_one_line_error(learn_with("pomdpx-name.json", j),
                        "unknown node \"tiger_1\" (did you mean 'tiger''?)", "tiger_1");
  j = prior;
  j["nodes"][0]["node"] = "haer";
  expect_one_line_error(learn_with("typo.json", j), "unknown node \"haer\" (did you mean 'hear'?)",
                        "typo");
  // A prior that excludes the file's own parent names the node, the action and the parent.
  j = prior;
  j["nodes"][0]["candidates"] = nlohmann::ordered_json::array();
  j["nodes"][0]["mean"]["parents"] = nlohmann::ordered_json::array();
  j["nodes"][0]["mean"]["rows"] = {{0.5, 0.5}};
  expect_one_line_error(learn_with("excluded.json", j),
                        "prior file '" + (tmp / "excluded.json").string() +
                            "': prior of node 'hear' under action 'listen': the domain's own "
                            "graph has the parent 'tiger''",
                        "excluded true parent");
  // Rewards too wide for the default exploration constant: the file is named, not --exploration.
  std::string wide = slurp(tmp / "tiger.pomdpx");
  const std::string rewards = "<ValueTable>-100 10 10 -100 -1 -1</ValueTable>";
  ASSERT_NE(wide.find(rewards), std::string::npos);
  wide.replace(wide.find(rewards), rewards.size(),
               "<ValueTable>-100 1e308 10 -100 -1 -1</ValueTable>");
  write(tmp / "wide.pomdpx", wide);
  expect_one_line_error(fbrl({"run", "--domain", (tmp / "wide.pomdpx").string(), "--agent", "pomcp",
                              "--runs", "1", "--episodes", "1", "--out", (tmp / "never").string()},
                             d),
                        "the rewards of '" + (tmp / "wide.pomdpx").string() + "' span 1e+308",
                        "reward 1e308");
  // A factored agent on a flat model names the file.
  write(tmp / "flat.pomdp",
        "discount: 0.9\nvalues: reward\nstates: a b\nactions: x\nobservations: o\n"
        "T:x\nidentity\nO:x\nuniform\nR:x : * : * : * 1\n");
  const std::string flat = (tmp / "flat.pomdp").string();
  std::string flat_message = "'";
  flat_message += flat;
  flat_message += "' is a flat model";
  expect_one_line_error(fbrl({"run", "--domain", flat, "--agent", "fba-pomcp", "--runs", "1",
                              "--episodes", "1", "--out", (tmp / "never").string()},
                             d),
                        flat_message, "fba-pomcp on .pomdp");
  // reproduce --slurm where sbatch cannot run: one line, nothing written.
  expect_one_line_error(
      fbrl({"reproduce", "--slurm", "--figure", "selftest", "--agents", "random", "--episodes", "2",
            "--out", (tmp / "fig").string(), "--sbatch", (tmp / "no-such-sbatch").string()},
           d),
      "cannot run '" + (tmp / "no-such-sbatch").string() + "'", "no sbatch");
  EXPECT_FALSE(fs::exists(tmp / "fig" / "slurm"));
  // bn: a range named as a range, an integer too large for the option, the structure's source.
  const Result seed =
      fbrl({"bn", "sample", "--network", "x.bif", "--rows", "1", "--seed", "-1"}, d);
  expect_one_line_error(seed, "'-1' is not a whole number from 0 to", "--seed -1");
  EXPECT_EQ(seed.err.find("1797693"), std::string::npos) << seed.err;
  write(tmp / "d.csv", "a,b\n0,1\n1,0\n");
  expect_one_line_error(
      fbrl({"bn", "learn", "--data", (tmp / "d.csv").string(), "--max-parents", "4294967297"}, d),
      "'4294967297' is not a whole number from 0 to 2147483647", "--max-parents 2^32+1");
  write(tmp / "one.bif",
        "network n {}\nvariable a { type discrete [ 2 ] { x, y }; }\n"
        "probability ( a ) { table 0.3, 0.7; }\n");
  write(tmp / "two.bif",
        "network n {}\nvariable a { type discrete [ 2 ] { x, y }; }\n"
        "variable b { type discrete [ 2 ] { x, y }; }\nprobability ( a ) { table 0.3, 0.7; }\n"
        "probability ( b ) { table 0.5, 0.5; }\n");
  const Result compare =
      fbrl({"bn", "compare", (tmp / "one.bif").string(), (tmp / "two.bif").string()}, d);
  expect_one_line_error(compare, "but '" + (tmp / "one.bif").string() + "' has 1", "bn compare");
  EXPECT_EQ(compare.err.find("the data"), std::string::npos) << compare.err;
  EXPECT_FALSE(fs::exists(tmp / "never"));
}

// --- PomdpX files as other tools write them
// -------------------------------------------------------

TEST(FilesCli, PomdpxFilesByContentWithAToleranceAndLearningWithoutAPriorSaid) {
  TempDir tmp;
  const fs::path d = io(tmp, "io");
  export_tiger(tmp / "tiger.pomdpx", "0.85", d);
  const std::string text = slurp(tmp / "tiger.pomdpx");
  int outs = 0;
  auto run = [&](const fs::path& domain, const std::string& agent, std::vector<std::string> extra) {
    return fbrl(tiny_run_args(domain, agent, tmp / ("out" + std::to_string(outs++)), extra), d);
  };
  // A PomdpX file named .xml is read as PomdpX (by its content), not as Cassandra's format.
  write(tmp / "tiger.xml", text);
  Result r = run(tmp / "tiger.xml", "pomcp", {});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err, "");
  // A row off by 1e-4, as SARSOP's files have: refused by default, renormalised (one warning)
  // under a wider --probability-tolerance.
  std::string off = text;
  const std::string row = "0.85 0.15000000000000002 0.15000000000000002 0.85";
  ASSERT_NE(off.find(row), std::string::npos);
  off.replace(off.find(row), row.size(), "0.85 0.1499 0.15000000000000002 0.85");
  write(tmp / "off.pomdpx", off);
  expect_one_line_error(run(tmp / "off.pomdpx", "pomcp", {}), "sums to 0.9999, not 1", "off row");
  r = run(tmp / "off.pomdpx", "pomcp", {"--probability-tolerance", "1e-3"});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(count_lines(r.err), 1u) << r.err;
  EXPECT_NE(r.err.find("fbrl: warning: '" + (tmp / "off.pomdpx").string() +
                       "': 1 rows of probabilities sum to 1 only within --probability-tolerance"),
            std::string::npos)
      << r.err;
  // A learning agent without --prior learns nothing: said in one warning; --prior with an agent
  // that plans on the true model is refused.
  r = run(tmp / "tiger.pomdpx", "fba-pomcp", {});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("without --prior learns nothing"), std::string::npos) << r.err;
  export_tiger(tmp / "t2.pomdpx", "0.85", d, tmp / "prior.json");
  expect_one_line_error(run(tmp / "t2.pomdpx", "pomcp", {"--prior", (tmp / "prior.json").string()}),
                        "has no effect with agent 'pomcp'", "pomcp --prior");
  // export lists the flags that shape a domain only.
  const Result help = fbrl({"export", "--help"}, d);
  EXPECT_NE(help.out.find("--tiger-listen-accuracy"), std::string::npos) << help.out;
  EXPECT_EQ(help.out.find("--particles"), std::string::npos) << help.out;
  EXPECT_EQ(help.out.find("--simulations"), std::string::npos) << help.out;
  // A header-only CSV scores 0, with a warning.
  write(tmp / "h.csv", "a,b\n");
  write(tmp / "two.bif",
        "network n {}\nvariable a { type discrete [ 2 ] { x, y }; }\n"
        "variable b { type discrete [ 2 ] { x, y }; }\nprobability ( a ) { table 0.3, 0.7; }\n"
        "probability ( b ) { table 0.5, 0.5; }\n");
  r = fbrl({"bn", "score", "--data", (tmp / "h.csv").string(), "--structure",
            (tmp / "two.bif").string()},
           d);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("has a header but no rows"), std::string::npos) << r.err;
}

}  // namespace
// --- fbrl nodes
// -----------------------------------------------------------------------------------

TEST(FilesCli, NodesListsThePriorAndPomdpxNameOfEveryNode) {
  TempDir tmp;
  const fs::path d = io(tmp, "io");
  // A file with a fully observed variable, a pair of names outside the x_0 / x_1 convention, and
  // a parent the rows ignore (rock_next's pos_0).
  auto uniform = [](const std::string& var) {
    return "<CondProb><Var>" + var +
           "</Var><Parent>null</Parent><Parameter><Entry><Instance>-</Instance><ProbTable>uniform"
           "</ProbTable></Entry></Parameter></CondProb>";
  };
  write(tmp / "m.pomdpx", R"(<pomdpx><Discount>0.9</Discount><Variable>
  <StateVar vnamePrev="pos_0" vnameCurr="pos_1" fullyObs="true"><NumValues>2</NumValues></StateVar>
  <StateVar vnamePrev="rock" vnameCurr="rock_next"><ValueEnum>good bad</ValueEnum></StateVar>
  <ObsVar vname="o"><ValueEnum>og ob</ValueEnum></ObsVar>
  <ActionVar vname="act"><ValueEnum>stay check</ValueEnum></ActionVar><RewardVar vname="r"/></Variable>
<InitialStateBelief>)" + uniform("pos_0") +
                              uniform("rock") + R"(</InitialStateBelief>
<StateTransitionFunction>
  <CondProb><Var>pos_1</Var><Parent>pos_0</Parent><Parameter><Entry><Instance>- -</Instance><ProbTable>identity</ProbTable></Entry></Parameter></CondProb>
  <CondProb><Var>rock_next</Var><Parent>rock pos_0</Parent><Parameter><Entry><Instance>- * -</Instance><ProbTable>identity</ProbTable></Entry></Parameter></CondProb>
</StateTransitionFunction>
<ObsFunction><CondProb><Var>o</Var><Parent>act rock_next</Parent><Parameter>
  <Entry><Instance>stay * -</Instance><ProbTable>0.5 0.5</ProbTable></Entry>
  <Entry><Instance>check - -</Instance><ProbTable>0.9 0.1 0.2 0.8</ProbTable></Entry>
</Parameter></CondProb></ObsFunction>
<RewardFunction><Func><Var>r</Var><Parent>null</Parent><Parameter><Entry><Instance></Instance><ValueTable>1</ValueTable></Entry></Parameter></Func></RewardFunction>
</pomdpx>)");
  Result r = fbrl({"nodes", "--domain", (tmp / "m.pomdpx").string()}, d);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out,
            "pos\n  pomdpx: pos_0\n  kind: state now\n  values: 0 1\n"
            "rock_next\n  pomdpx: rock\n  kind: state now\n  values: good bad\n"
            "pos'\n  pomdpx: pos_1\n  kind: state next\n  values: 0 1\n"
            "  parents under stay, check: pos\n"
            "rock_next'\n  pomdpx: rock_next\n  kind: state next\n  values: good bad\n"
            "  parents under stay, check: rock_next\n"
            "o\n  pomdpx: o\n  kind: observation\n  values: og ob\n"
            "  parents under stay: (none)\n  parents under check: rock_next'\n"
            "pos_1\n  pomdpx: pos_1\n  kind: observation\n  values: 0 1\n"
            "  parents under stay, check: pos'\n");
  // A built-in domain, and its export read back (with fbrl's episode-end variable, which is not
  // a node): the same nodes, names and parents.
  r = fbrl({"nodes", "--domain", "tiger"}, d);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("tiger'\n  pomdpx: tiger_1\n  kind: state next\n  values: left right\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("hear\n  pomdpx: hear\n  kind: observation\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  parents under listen: tiger'\n"), std::string::npos) << r.out;
  export_tiger(tmp / "tiger.pomdpx", "0.85", d);
  const Result back = fbrl({"nodes", "--domain", (tmp / "tiger.pomdpx").string()}, d);
  ASSERT_EQ(back.status, 0) << back.err;
  EXPECT_EQ(back.out, r.out);
  // Built-in domains too large to export are listed (RockSample 7 x 8).
  r = fbrl({"nodes", "--domain", "rocksample"}, d);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("  pomdpx: "), std::string::npos);
}

}  // namespace fbrl::testing
