// Helpers of the `fbrl bn ...` command-line tests: run the fbrl binary in a per-test folder and
// check the one-line error of bad input.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace fbrl::bn::cli_test {

struct CliRun {
  int exit_code = -1;
  std::string out;
  std::string err;
};

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// A folder of its own for the running test: <work dir>/<suite>/<test>.
inline std::filesystem::path work_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::filesystem::path dir =
      std::filesystem::path(FBRL_BN_CLI_WORK_DIR) / info->test_suite_name() / info->name();
  std::filesystem::create_directories(dir);
  return dir;
}

inline std::filesystem::path write_file(const std::string& name, const std::string& text) {
  const std::filesystem::path p = work_dir() / name;
  std::ofstream(p) << text;
  return p;
}

/// Runs `fbrl <args>` (the shell splits args) with its output in the test's folder.
/// FBRL_BN_CLI_EXE overrides the binary (e.g. to test another build of the same sources).
inline CliRun run(const std::string& args) {
  const std::filesystem::path dir = work_dir();
  const char* exe = std::getenv("FBRL_BN_CLI_EXE");
  const std::string cmd = std::string("'") + (exe != nullptr ? exe : FBRL_EXE) + "' " + args +
                          " >'" + (dir / "stdout").string() + "' 2>'" + (dir / "stderr").string() +
                          "'";
  const int status = std::system(cmd.c_str());
  CliRun r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(dir / "stdout");
  r.err = slurp(dir / "stderr");
  return r;
}

/// Bad input: exit code 2, nothing on stdout, exactly one line on stderr that contains `needle`.
inline void expect_one_line_error(const std::string& args, const std::string& needle) {
  const CliRun r = run(args);
  EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
  EXPECT_EQ(r.err.rfind("fbrl: error: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << "expected '" << needle << "' in " << r.err;
}

}  // namespace fbrl::bn::cli_test
