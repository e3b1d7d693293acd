// The atomic writer (apps/atomic_file.hpp) on targets that are not regular files: a FIFO and a
// device node are written as streams and stay what they were, a symbolic link is written through
// (the file it names is replaced in its own folder, the link stays a link), and nothing beside
// the named path is created. The system's /dev/null and /dev/full are only written to, never
// replaced; device nodes of the test's own are made in a temporary folder (mknod, as root).
#include <fcntl.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "atomic_file.hpp"
#include "experiment_test_support.hpp"
#include "fbrl/bn/error.hpp"

namespace fbrl::testing {
namespace {

namespace fs = std::filesystem;
using apps::AtomicFile;
using apps::write_file_atomically;

std::size_t entries_in(const fs::path& dir) {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::recursive_directory_iterator(dir)) ++n;
  return n;
}

bool is_char_device(const fs::path& path) {
  struct stat st {};
  return ::lstat(path.c_str(), &st) == 0 && S_ISCHR(st.st_mode);
}

// Opens `fifo` for reading and writing without blocking (Linux): the writer under test then finds a
// reader, and what it writes waits in the pipe's buffer (64 KiB) for read_all().
int open_fifo_end(const fs::path& fifo) { return ::open(fifo.c_str(), O_RDWR | O_NONBLOCK); }

// Everything waiting in the pipe now (never blocks: a writer that replaced the FIFO instead of
// writing to it leaves nothing, and the test fails instead of hanging).
std::string read_all(int fd) {
  std::string out;
  char buf[4096];
  for (ssize_t n; (n = ::read(fd, buf, sizeof buf)) > 0;)
    out.append(buf, static_cast<std::size_t>(n));
  return out;
}

TEST(AtomicFileTargets, AFifoIsWrittenAsAStreamAndStaysAFifo) {
  TempDir tmp;
  const fs::path fifo = tmp / "pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const int fd = open_fifo_end(fifo);
  ASSERT_GE(fd, 0);
  const std::string text(20000, 'f');  // within the pipe's buffer
  write_file_atomically(fifo, text, /*sync=*/true);
  EXPECT_EQ(read_all(fd), text);
  ::close(fd);
  EXPECT_EQ(fs::status(fifo).type(), fs::file_type::fifo);
  EXPECT_EQ(entries_in(tmp.path()), 1u);  // no temporary file beside it
}

TEST(AtomicFileTargets, ASymlinkIsWrittenThroughAndStaysALink) {
  TempDir tmp;
  fs::create_directories(tmp / "real");
  fs::create_directories(tmp / "links");
  std::ofstream(tmp / "real" / "target.txt") << "old";
  fs::create_symlink("../real/target.txt", tmp / "links" / "link.txt");  // relative target
  write_file_atomically(tmp / "links" / "link.txt", "new");
  EXPECT_TRUE(fs::is_symlink(tmp / "links" / "link.txt"));
  EXPECT_EQ(fs::read_symlink(tmp / "links" / "link.txt"), "../real/target.txt");
  EXPECT_EQ(slurp(tmp / "real" / "target.txt"), "new");
  // A link to a link, and a dangling link: the file at the end of the chain is written.
  fs::create_symlink(tmp / "links" / "link.txt", tmp / "links" / "link2.txt");
  write_file_atomically(tmp / "links" / "link2.txt", "newer");
  EXPECT_EQ(slurp(tmp / "real" / "target.txt"), "newer");
  fs::create_symlink("made.txt", tmp / "real" / "dangling");
  write_file_atomically(tmp / "real" / "dangling", "made");
  EXPECT_TRUE(fs::is_symlink(tmp / "real" / "dangling"));
  EXPECT_EQ(slurp(tmp / "real" / "made.txt"), "made");
  // Nothing else appeared: real/{target.txt, dangling, made.txt}, links/{link.txt, link2.txt}.
  EXPECT_EQ(entries_in(tmp.path()), 7u);
  // Not committed: the file the link names is as it was, the link too.
  {
    AtomicFile file(tmp / "links" / "link.txt");
    file.write(std::string(200000, 'x'));
  }
  EXPECT_EQ(slurp(tmp / "real" / "target.txt"), "newer");
  EXPECT_EQ(entries_in(tmp.path()), 7u);
  // A link to a folder is a folder.
  fs::create_symlink(tmp / "real", tmp / "folder-link");
  EXPECT_THROW(write_file_atomically(tmp / "folder-link", "x"), Error);
  EXPECT_TRUE(fs::is_symlink(tmp / "folder-link"));
}

TEST(AtomicFileTargets, DeviceNodesAreWrittenInPlaceNeverReplaced) {
  // The system's null device: written, and still the same character device.
  struct stat before {};
  ASSERT_EQ(::stat("/dev/null", &before), 0);
  write_file_atomically("/dev/null", std::string(100000, 'n'), /*sync=*/true);
  struct stat after {};
  ASSERT_EQ(::stat("/dev/null", &after), 0);
  EXPECT_TRUE(S_ISCHR(after.st_mode));
  EXPECT_EQ(before.st_rdev, after.st_rdev);
  EXPECT_EQ(before.st_ino, after.st_ino);
  // /dev/full fails every write: a clear error naming it, and it stays a device.
  if (fs::exists("/dev/full")) {
    std::string message;
    try {
      write_file_atomically("/dev/full", "x");
    } catch (const Error& e) {
      message = e.what();
    }
    EXPECT_NE(message.find("cannot write '/dev/full': No space left on device"), std::string::npos)
        << message;
    EXPECT_TRUE(is_char_device("/dev/full"));
  }
}

TEST(AtomicFileTargets, APrivateDeviceNodeIsNotReplaced) {
  // A null device of the test's own, in a temporary folder (needs root to make).
  TempDir tmp;
  const fs::path node = tmp / "null";
  if (::mknod(node.c_str(), S_IFCHR | 0666, makedev(1, 3)) != 0) GTEST_SKIP() << "mknod needs root";
  write_file_atomically(node, "through the device");
  EXPECT_TRUE(is_char_device(node));
  EXPECT_EQ(entries_in(tmp.path()), 1u);
  // Through a symlink to it, too.
  fs::create_symlink(node, tmp / "link");
  write_file_atomically(tmp / "link", "again");
  EXPECT_TRUE(is_char_device(node));
  EXPECT_TRUE(fs::is_symlink(tmp / "link"));
  EXPECT_EQ(entries_in(tmp.path()), 2u);
}

TEST(AtomicFileTargets, OnlyItsOwnTemporariesAreTakenForLeftovers) {
  EXPECT_TRUE(apps::is_atomic_temporary("runs/run-000003.jsonl.tmp-4242-17"));
  EXPECT_TRUE(apps::is_atomic_temporary("summary.csv.tmp-1-0"));
  // A user's files that merely look alike are never removed as leftovers.
  EXPECT_FALSE(apps::is_atomic_temporary("notes.tmp-draft"));
  EXPECT_FALSE(apps::is_atomic_temporary("plan.tmp-2024"));
  EXPECT_FALSE(apps::is_atomic_temporary("a.tmp-1-2.bak"));
  EXPECT_FALSE(apps::is_atomic_temporary(".tmp-1-2"));
}

TEST(AtomicFileTargets, OnlyATemporaryWhoseWriterIsGoneIsStale) {
  const std::string own = std::to_string(::getpid());
  // This process, and init (pid 1, alive on every machine): writers that may still be writing.
  EXPECT_FALSE(apps::is_stale_atomic_temporary("runs/run-000003.jsonl.tmp-" + own + "-4"));
  EXPECT_FALSE(apps::is_stale_atomic_temporary("summary.csv.tmp-1-0"));
  // No process has these pids.
  EXPECT_TRUE(apps::is_stale_atomic_temporary(std::string("summary.csv.tmp-") + kDeadPid + "-0"));
  EXPECT_TRUE(apps::is_stale_atomic_temporary("summary.csv.tmp-0-3"));
  EXPECT_TRUE(apps::is_stale_atomic_temporary("summary.csv.tmp-99999999999999999999-3"));
  // Not a temporary at all.
  EXPECT_FALSE(apps::is_stale_atomic_temporary(std::string("notes.tmp-") + kDeadPid));
}

}  // namespace
}  // namespace fbrl::testing
