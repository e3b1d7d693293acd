// Helpers of the tests that drive the built `fbrl` binary (FBRL_EXE) as a real process.
#pragma once

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "experiment_test_support.hpp"

extern char** environ;

namespace fbrl::testing {

struct Result {
  int status = -1;  ///< exit code, or 1000 + the signal that ended the process
  std::string out;
  std::string err;
};

/// Starts `argv` (argv[0] a path) with stdout and stderr to files in `dir`, in the working
/// folder `cwd` (empty: this process's); returns the pid.
inline pid_t spawn_process(std::vector<std::string> all, const std::filesystem::path& dir,
                           const std::filesystem::path& cwd = {}) {
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  const std::string out = (dir / "stdout.txt").string();
  const std::string err = (dir / "stderr.txt").string();
  posix_spawn_file_actions_addopen(&actions, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (!cwd.empty()) posix_spawn_file_actions_addchdir_np(&actions, cwd.c_str());
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  EXPECT_EQ(rc, 0) << "cannot start " << all[0];
  return pid;
}

/// Starts fbrl with `args` (see spawn_process).
inline pid_t spawn_fbrl(const std::vector<std::string>& args, const std::filesystem::path& dir,
                        const std::filesystem::path& cwd = {}) {
  std::vector<std::string> all = {FBRL_EXE};
  all.insert(all.end(), args.begin(), args.end());
  return spawn_process(std::move(all), dir, cwd);
}

inline Result wait_fbrl(pid_t pid, const std::filesystem::path& dir) {
  Result r;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
  }
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : 1000 + WTERMSIG(status);
  r.out = slurp(dir / "stdout.txt");
  r.err = slurp(dir / "stderr.txt");
  return r;
}

inline Result fbrl(const std::vector<std::string>& args, const std::filesystem::path& dir,
                   const std::filesystem::path& cwd = {}) {
  return wait_fbrl(spawn_fbrl(args, dir, cwd), dir);
}

/// A refusal as the CLI reports one: exit 2, one line on stderr starting "fbrl: error: " and
/// holding `needle`; `what` names the case in failure messages.
inline void expect_one_line_error(const Result& r, const std::string& needle,
                                  const std::string& what) {
  EXPECT_EQ(r.status, 2) << what << "\n" << r.err;
  EXPECT_EQ(count_lines(r.err), 1u) << what << "\n" << r.err;
  EXPECT_EQ(r.err.rfind("fbrl: error: ", 0), 0u) << what << "\n" << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos)
      << what << ": expected '" << needle << "' in " << r.err;
}

/// The arguments of a tiny `fbrl run` (1 run of 1 episode, 4 simulations and particles, horizon
/// 2, quiet) of `agent` on `domain`, writing to `out`, then `extra`.
inline std::vector<std::string> tiny_run_args(const std::filesystem::path& domain,
                                              const std::string& agent,
                                              const std::filesystem::path& out,
                                              const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args = {
      "run",        "--domain", domain.string(), "--agent",   agent,         "--runs", "1",
      "--episodes", "1",        "--simulations", "4",         "--particles", "4",      "--horizon",
      "2",          "--quiet",  "--out",         out.string()};
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

}  // namespace fbrl::testing
