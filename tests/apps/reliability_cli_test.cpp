// What fbrl guarantees about its output files, checked through the built `fbrl` binary with real
// processes: one writer per experiment folder (two processes on one folder, a resume while a run
// is going, kill -9 then --resume), model files pinned by path and content, atomic output files
// (SIGINT and a file size limit during `bn sample --output`), sizes refused before memory is
// spent, and one-line messages that name the right thing.
#include <signal.h>
#include <sys/wait.h>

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

// Classic Tiger in Cassandra's format; `listen` (line 9) and the discount line vary per test.
std::string tiger_text(const std::string& listen_accuracy = "0.85 0.15\n0.15 0.85",
                       const std::string& discount_line = "discount: 0.9") {
  return discount_line +
         "\nvalues: reward\nstates: tl tr\nactions: listen open-left open-right\n"
         "observations: tl tr\nT:listen\nidentity\nT:open-left\nuniform\nT:open-right\nuniform\n"
         "O:listen\n" +
         listen_accuracy +
         "\nO:open-left\nuniform\nO:open-right\nuniform\nR:listen : * : * : * -1\n"
         "R:open-left : tl : * : * -100\nR:open-left : tr : * : * 10\n"
         "R:open-right : tl : * : * 10\nR:open-right : tr : * : * -100\n";
}

void write(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

// A folder for one process's stdout and stderr.
fs::path io(const TempDir& tmp, const std::string& name) {
  fs::create_directories(tmp / name);
  return tmp / name;
}

// A run that never finishes by itself (a million runs of 200 episodes, one thread).
std::vector<std::string> endless(const fs::path& out) {
  return {"run",     "--domain",   "coin",  "--agent",   "random", "--runs",
          "1000000", "--episodes", "200",   "--threads", "1",      "--max-total-episodes",
          "1e9",     "--quiet",    "--out", out.string()};
}

// Kills (SIGKILL) the processes that are still running when the test ends, even a failed one.
struct Reaper {
  std::vector<pid_t> pids;
  ~Reaper() {
    for (const pid_t pid : pids)
      if (waitpid(pid, nullptr, WNOHANG) == 0) {
        kill(pid, SIGKILL);
        waitpid(pid, nullptr, 0);
      }
  }
};

// Polls (up to a minute, never a timing assertion) until `ready` holds.
template <class F>
bool eventually(F&& ready) {
  for (int i = 0; i < 60000; ++i) {
    if (ready()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return false;
}

bool is_temporary(const fs::path& p) {
  return p.filename().string().find(".tmp-") != std::string::npos;
}

std::size_t temporaries_in(const fs::path& dir) {
  std::size_t n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) n += is_temporary(e.path());
  return n;
}

// --- one writer per folder --------------------------------------------------------------------

TEST(ReliabilityCli, ResumeWhileRunningIsRefusedAndKillNineLeavesNoLock) {
  TempDir tmp;
  const fs::path out = tmp / "exp";
  const pid_t running = spawn_fbrl(endless(out), io(tmp, "a"));
  const Reaper reaper{{running}};
  ASSERT_TRUE(eventually([&] { return fs::exists(out / "runs" / "run-000000.jsonl"); }));
  // A second writer, here a --resume, is refused: the message names the folder and the pid.
  const std::vector<std::string> resume = {"run",     "--resume", "--run-limit", "1",
                                           "--quiet", "--out",    out.string()};
  const Result refused = fbrl(resume, io(tmp, "b"));
  expect_one_line_error(refused, "pid " + std::to_string(running) + ")", "resume while running");
  EXPECT_NE(refused.err.find(out.string()), std::string::npos) << refused.err;
  // kill -9: the kernel drops the lock with the process, and --resume continues the folder.
  ASSERT_EQ(kill(running, SIGKILL), 0);
  EXPECT_EQ(wait_fbrl(running, tmp / "a").status, 1000 + SIGKILL);
  const std::size_t before = count_lines(slurp(out / "episodes.jsonl"));
  const Result resumed = fbrl(resume, io(tmp, "c"));
  EXPECT_EQ(resumed.status, 0) << resumed.err;
  EXPECT_GT(count_lines(slurp(out / "episodes.jsonl")), before);
  EXPECT_EQ(count_lines(slurp(out / "episodes.jsonl")) % 200, 0u);
}

TEST(ReliabilityCli, TwoProcessesStartedOnOneFolderExactlyOneProceeds) {
  TempDir tmp;
  const fs::path out = tmp / "race";
  const pid_t pids[2] = {spawn_fbrl(endless(out), io(tmp, "p0")),
                         spawn_fbrl(endless(out), io(tmp, "p1"))};
  const Reaper reaper{{pids[0], pids[1]}};
  // Neither ends by itself unless it is refused: wait until one has ended.
  int ended = -1;
  int status = 0;
  ASSERT_TRUE(eventually([&] {
    for (int k = 0; k < 2; ++k)
      if (waitpid(pids[k], &status, WNOHANG) == pids[k]) {
        ended = k;
        return true;
      }
    return false;
  }));
  ASSERT_TRUE(ended == 0 || ended == 1);
  const int other = 1 - ended;
  const std::string folder[2] = {"p0", "p1"};
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 2);
  const std::string err = slurp(tmp / folder[ended] / "stderr.txt");
  EXPECT_NE(err.find("in use by another fbrl process (pid " + std::to_string(pids[other]) + ")"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find(out.string()), std::string::npos) << err;
  EXPECT_EQ(count_lines(err), 1u) << err;
  // The other one is running; once it has finished a run, SIGINT stops it cleanly.
  ASSERT_TRUE(eventually([&] { return fs::exists(out / "runs" / "run-000000.jsonl"); }));
  EXPECT_EQ(waitpid(pids[other], &status, WNOHANG), 0);
  ASSERT_EQ(kill(pids[other], SIGINT), 0);
  EXPECT_EQ(wait_fbrl(pids[other], tmp / folder[other]).status, 130);
}

// --- pinned model files
// ---------------------------------------------------------------------------

TEST(ReliabilityCli, ModelFilesArePinnedByAbsolutePathAndContent) {
  TempDir tmp;
  const fs::path work = io(tmp, "work");
  const fs::path elsewhere = io(tmp, "elsewhere");
  write(work / "model.pomdp", tiger_text());
  write(work / "prior.pomdp", tiger_text("0.7 0.3\n0.3 0.7"));
  const fs::path out = tmp / "exp";
  // Relative paths, from `work`.
  Result r =
      fbrl({"run",         "--domain",    "model.pomdp", "--agent",    "ba-pomcp", "--prior-pomdp",
            "prior.pomdp", "--runs",      "4",           "--episodes", "1",        "--simulations",
            "8",           "--particles", "8",           "--horizon",  "3",        "--run-limit",
            "2",           "--quiet",     "--out",       out.string()},
           work, work);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto config = nlohmann::ordered_json::parse(slurp(out / "config.json"));
  const std::string model = fs::absolute(work / "model.pomdp").string();
  const std::string prior = fs::absolute(work / "prior.pomdp").string();
  EXPECT_EQ(config["experiment"]["domain"], model);
  EXPECT_EQ(config["experiment"]["prior_pomdp"], prior);
  EXPECT_EQ(config["inputs"]["domain"]["path"], model);
  EXPECT_EQ(config["inputs"]["domain"]["fnv1a64"].get<std::string>().size(), 16u);
  EXPECT_EQ(config["inputs"]["prior_pomdp"]["path"], prior);
  const std::vector<std::string> resume = {"run", "--resume", "--quiet", "--out", out.string()};
  // A changed file, the domain or the prior, refuses the resume and names the file.
  write(work / "model.pomdp", tiger_text("0.8 0.2\n0.2 0.8"));
  r = fbrl(resume, elsewhere, elsewhere);
  expect_one_line_error(r, "'" + model + "' (domain) has changed", "changed domain file");
  write(work / "model.pomdp", tiger_text());
  write(work / "prior.pomdp", tiger_text("0.6 0.4\n0.4 0.6"));
  r = fbrl(resume, elsewhere, elsewhere);
  expect_one_line_error(r, "'" + prior + "' (prior_pomdp) has changed", "changed prior file");
  // Back as they were: the resume, from another folder, finishes the experiment.
  write(work / "prior.pomdp", tiger_text("0.7 0.3\n0.3 0.7"));
  r = fbrl(resume, elsewhere, elsewhere);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("4 runs"), std::string::npos) << r.out;
}

// --- atomic outputs
// -------------------------------------------------------------------------------

const char* const kTwoNodes =
    "network n {}\nvariable a { type discrete [ 2 ] { x, y }; }\n"
    "variable b { type discrete [ 2 ] { x, y }; }\nprobability ( a ) { table 0.3, 0.7; }\n"
    "probability ( b | a ) { (x) 0.9, 0.1; (y) 0.2, 0.8; }\n";

TEST(ReliabilityCli, BnSampleOutputIsAtomicUnderSigintAndAFileSizeLimit) {
  TempDir tmp;
  write(tmp / "n.bif", kTwoNodes);
  const fs::path csv = tmp / "samples.csv";
  const pid_t pid = spawn_fbrl({"bn", "sample", "--network", (tmp / "n.bif").string(), "--rows",
                                "20000000", "--seed", "3", "--output", csv.string()},
                               io(tmp, "a"));
  const Reaper reaper{{pid}};
  ASSERT_TRUE(eventually([&] { return fs::exists(csv) || temporaries_in(tmp.path()) > 0; }));
  ASSERT_EQ(kill(pid, SIGINT), 0);
  EXPECT_EQ(wait_fbrl(pid, tmp / "a").status, 130);  // as an interrupted `fbrl run`
  EXPECT_FALSE(fs::exists(csv));
  EXPECT_EQ(temporaries_in(tmp.path()), 0u);
  // SIGTERM alike.
  const pid_t term = spawn_fbrl({"bn", "sample", "--network", (tmp / "n.bif").string(), "--rows",
                                 "20000000", "--seed", "3", "--output", csv.string()},
                                io(tmp, "t"));
  const Reaper term_reaper{{term}};
  ASSERT_TRUE(eventually([&] { return temporaries_in(tmp.path()) > 0; }));
  ASSERT_EQ(kill(term, SIGTERM), 0);
  EXPECT_EQ(wait_fbrl(term, tmp / "t").status, 130);
  EXPECT_FALSE(fs::exists(csv));
  EXPECT_EQ(temporaries_in(tmp.path()), 0u);
  // To stdout (no --output): SIGTERM exits with 130 too, not by the signal (143 in a shell).
  const fs::path piped = io(tmp, "s");
  const pid_t to_stdout = spawn_fbrl(
      {"bn", "sample", "--network", (tmp / "n.bif").string(), "--rows", "20000000", "--seed", "3"},
      piped);
  const Reaper stdout_reaper{{to_stdout}};
  ASSERT_TRUE(eventually([&] { return fs::file_size(piped / "stdout.txt") > 0; }));
  ASSERT_EQ(kill(to_stdout, SIGTERM), 0);
  EXPECT_EQ(wait_fbrl(to_stdout, piped).status, 130);
  // A file size limit of 64 KiB (what a full disk does): an error, nothing at the target name.
  const Result r = wait_fbrl(
      spawn_process({"/bin/sh", "-c",
                     "ulimit -f 128 && exec \"$0\" bn sample --network \"$1\" --rows 200000 "
                     "--output \"$2\"",
                     FBRL_EXE, (tmp / "n.bif").string(), csv.string()},
                    io(tmp, "b")),
      tmp / "b");
  expect_one_line_error(r, "cannot write '" + csv.string() + "'", "file size limit");
  EXPECT_FALSE(fs::exists(csv));
  EXPECT_EQ(temporaries_in(tmp.path()), 0u);
  // Finished, the file is complete.
  ASSERT_EQ(fbrl({"bn", "sample", "--network", (tmp / "n.bif").string(), "--rows", "5", "--output",
                  csv.string()},
                 io(tmp, "c"))
                .status,
            0);
  EXPECT_EQ(count_lines(slurp(csv)), 6u);
}

// --- sizes before memory ------------------------------------------------------------------------

TEST(ReliabilityCli, SizesAreRefusedBeforeAnythingIsWrittenOrAllocated) {
  TempDir tmp;
  const fs::path out = tmp / "exp";
  auto run = [&](const std::string& runs, const std::string& episodes) {
    return fbrl({"run", "--domain", "coin", "--agent", "random", "--runs", runs, "--episodes",
                 episodes, "--run-limit", "1", "--quiet", "--out", out.string()},
                io(tmp, "io"));
  };
  expect_one_line_error(run("100000", "200"), "raise the limit with --max-total-episodes",
                        "2e7 episodes");
  expect_one_line_error(run("2", "1e15"), "over the limit of 1e+07", "--episodes 1e15");
  expect_one_line_error(run("1e12", "1"), "--max-total-episodes", "--runs 1e12");
  EXPECT_FALSE(fs::exists(out));
  // Nothing was left behind: the corrected command runs.
  EXPECT_EQ(run("2", "3").status, 0);
  write(tmp / "n.bif", kTwoNodes);
  expect_one_line_error(fbrl({"bn", "sample", "--network", (tmp / "n.bif").string(), "--rows",
                              "9999999999999", "--output", (tmp / "x.csv").string()},
                             io(tmp, "io")),
                        "raise it with --max-values", "bn sample --rows 9999999999999");
  EXPECT_FALSE(fs::exists(tmp / "x.csv"));
}

TEST(ReliabilityCli, BnMcmcJsonListsTheSameEdgesAsTheText) {
  TempDir tmp;
  std::string csv = "a,b,c\n";
  for (int i = 0; i < 30; ++i)
    csv += std::to_string(i % 2) + "," + std::to_string((i / 2) % 2) + "," +
           std::to_string(i % 3 == 0) + "\n";
  write(tmp / "d.csv", csv);
  for (const std::string max_parents : {"0", "2"}) {
    const std::vector<std::string> base = {
        "bn", "mcmc",   "--data", (tmp / "d.csv").string(), "--iterations", "300", "--burn-in",
        "50", "--seed", "4",      "--max-parents",          max_parents};
    const Result text = fbrl(base, io(tmp, "t"));
    std::vector<std::string> json_args = base;
    json_args.push_back("--json");
    const Result json = fbrl(json_args, io(tmp, "j"));
    ASSERT_EQ(text.status, 0) << text.err;
    ASSERT_EQ(json.status, 0) << json.err;
    std::vector<std::string> from_text;
    std::istringstream lines(text.out);
    for (std::string line; std::getline(lines, line);) {
      const auto arrow = line.find(" -> ");
      if (line.empty() || line[0] == '#' || arrow == std::string::npos) continue;
      const auto name_start = line.find("  ") + 2;
      from_text.push_back(line.substr(name_start, arrow - name_start) + ">" +
                          line.substr(arrow + 4));
    }
    std::vector<std::string> from_json;
    const auto parsed = nlohmann::json::parse(json.out);
    for (const auto& e : parsed["edges"]) {
      EXPECT_GT(e["probability"].get<double>(), 0.0);
      from_json.push_back(e["from"].get<std::string>() + ">" + e["to"].get<std::string>());
    }
    EXPECT_EQ(from_text, from_json) << "--max-parents " << max_parents;
    if (max_parents == "0") {
      EXPECT_TRUE(from_json.empty());
    } else {
      EXPECT_FALSE(from_json.empty());
    }
  }
}

// --- messages that name the right thing
// -----------------------------------------------------------

TEST(ReliabilityCli, MessagesNameWhatIsWrong) {
  TempDir tmp;
  const fs::path d = io(tmp, "io");
  expect_one_line_error(fbrl({"foo"}, d), "unknown command 'foo'", "fbrl foo");
  expect_one_line_error(fbrl({"bn", "foo"}, d), "unknown command 'foo'", "fbrl bn foo");
  // A directory where a file is expected.
  fs::create_directories(tmp / "folder.pomdp");
  expect_one_line_error(fbrl({"bn", "score", "--data", (tmp / "folder.pomdp").string(),
                              "--structure", (tmp / "folder.pomdp").string()},
                             d),
                        (tmp / "folder.pomdp").string() + "': it is a directory", "bn dir");
  expect_one_line_error(
      fbrl({"run", "--domain", (tmp / "folder.pomdp").string(), "--agent", "pomcp", "--runs", "1",
            "--episodes", "1", "--out", (tmp / "never").string()},
           d),
      (tmp / "folder.pomdp").string() + "': it is a directory", "run dir");
  // Resuming: another domain, a folder with no experiment.
  const fs::path out = tmp / "exp";
  ASSERT_EQ(fbrl({"run", "--domain", "coin", "--agent", "random", "--runs", "1", "--episodes", "1",
                  "--quiet", "--out", out.string()},
                 d)
                .status,
            0);
  expect_one_line_error(
      fbrl({"run", "--resume", "--domain", "gridworld", "--out", out.string()}, d),
      "different experiment: domain 'coin', not 'gridworld'", "resume, other domain");
  expect_one_line_error(fbrl({"run", "--resume", "--out", (tmp / "nothing").string()}, d),
                        "no experiment in '" + (tmp / "nothing").string() + "'",
                        "resume, no folder");
  EXPECT_FALSE(fs::exists(tmp / "nothing"));
  // `discount: 0` is the file's fault, at its line.
  write(tmp / "zero.pomdp", tiger_text("0.85 0.15\n0.15 0.85", "# gamma\ndiscount: 0"));
  expect_one_line_error(fbrl({"run", "--domain", (tmp / "zero.pomdp").string(), "--agent", "pomcp",
                              "--runs", "1", "--episodes", "1", "--out", (tmp / "never").string()},
                             d),
                        "zero.pomdp:2: the discount must be in (0, 1]", "discount 0");
  // More threads than the machine runs at once: one warning line of fbrl's own, and the run.
  const Result many =
      fbrl({"run", "--domain", "coin", "--agent", "random", "--runs", "1", "--episodes", "1",
            "--threads", "1000", "--quiet", "--out", (tmp / "many").string()},
           d);
  EXPECT_EQ(many.status, 0) << many.err;
  EXPECT_EQ(count_lines(many.err), 1u) << many.err;
  EXPECT_EQ(many.err.rfind("fbrl: warning: --threads 1000 is more than the ", 0), 0u) << many.err;
  // A binary file given as BIF: its bytes are escaped, never echoed.
  write(tmp / "binary.bif", std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR\xff\xfe", 17));
  const Result binary =
      fbrl({"bn", "sample", "--network", (tmp / "binary.bif").string(), "--rows", "1"}, d);
  expect_one_line_error(binary, "\\x89", "binary BIF");
  for (std::size_t k = 0; k + 1 < binary.err.size(); ++k)
    EXPECT_TRUE(binary.err[k] >= 0x20 && binary.err[k] < 0x7f)
        << "byte " << k << ": " << binary.err;
  // Negative values where they make no sense.
  expect_one_line_error(fbrl({"bn", "sample", "--network", (tmp / "binary.bif").string(), "--rows",
                              "1", "--seed", "-1"},
                             d),
                        "--seed", "bn --seed -1");
  write(tmp / "d.csv", "a,b\n0,1\n1,0\n");
  expect_one_line_error(
      fbrl({"bn", "mcmc", "--data", (tmp / "d.csv").string(), "--max-parents", "-1"}, d),
      "--max-parents", "bn --max-parents -1");
  EXPECT_FALSE(fs::exists(tmp / "never"));
}

TEST(ReliabilityCli, ModelFilesByContentWhateverTheirName) {
  TempDir tmp;
  const fs::path d = io(tmp, "io");
  write(tmp / "tiger.aaai.POMDP", tiger_text());
  write(tmp / "tiger-model", tiger_text());
  for (const std::string name : {"tiger.aaai.POMDP", "tiger-model"}) {
    const Result r = fbrl({"run", "--domain", (tmp / name).string(), "--agent", "pomcp", "--runs",
                           "1", "--episodes", "1", "--simulations", "8", "--horizon", "3",
                           "--quiet", "--out", (tmp / ("out-" + name)).string()},
                          d);
    EXPECT_EQ(r.status, 0) << name << ": " << r.err;
  }
  // A name that is neither a domain nor a file keeps its message.
  expect_one_line_error(fbrl({"run", "--domain", "tiger-modell", "--agent", "pomcp", "--runs", "1",
                              "--episodes", "1", "--out", (tmp / "never").string()},
                             d),
                        "unknown domain 'tiger-modell'", "unknown name");
  // A file-level error names the file without a line 0.
  write(tmp / "nodisc.POMDP", tiger_text("0.85 0.15\n0.15 0.85", "# no discount"));
  const Result r = fbrl({"run", "--domain", (tmp / "nodisc.POMDP").string(), "--agent", "pomcp",
                         "--runs", "1", "--episodes", "1", "--out", (tmp / "never").string()},
                        d);
  expect_one_line_error(r, "nodisc.POMDP: the file has no 'discount:' line", "no discount");
  EXPECT_EQ(r.err.find(":0:"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace fbrl::testing
