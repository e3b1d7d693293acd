#include "atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <limits>
#include <mutex>
#include <optional>
#include <string>

#include "fbrl/bn/error.hpp"

namespace fbrl::apps {
namespace {

namespace fs = std::filesystem;

std::string errno_text() { return std::strerror(errno); }

// The temporary files being written, for the signal handler: a fixed table (no allocation in the
// handler), each slot claimed with an atomic flag. More files at once than slots are still
// written atomically; only their clean-up on a signal is skipped.
constexpr int kSlots = 32;
constexpr std::size_t kPathMax = 4096;
struct Slot {
  std::atomic<bool> used{false};
  std::array<char, kPathMax> path{};
};
std::array<Slot, kSlots> g_slots;

// Exits with 130 on SIGINT and SIGTERM alike, as an interrupted `fbrl run` does.
extern "C" void remove_temporaries_and_die(int /*sig*/) {
  for (auto& slot : g_slots)
    if (slot.used.load()) ::unlink(slot.path.data());
  ::_exit(130);
}

// Installs the clean-up handler (exit code 130) for SIGINT and SIGTERM where the program left the
// default (a program with its own handler, such as the experiment runner, stops cleanly by
// itself). A file size limit (ulimit -f) becomes a write error (EFBIG) instead of a silent death,
// like a full disk.
void install_handler_once() {
  static std::once_flag once;
  std::call_once(once, [] {
    struct sigaction xfsz {};
    if (sigaction(SIGXFSZ, nullptr, &xfsz) == 0 && xfsz.sa_handler == SIG_DFL)
      std::signal(SIGXFSZ, SIG_IGN);
    for (int sig : {SIGINT, SIGTERM}) {
      struct sigaction old {};
      if (sigaction(sig, nullptr, &old) != 0 || old.sa_handler != SIG_DFL) continue;
      struct sigaction sa {};
      sa.sa_handler = remove_temporaries_and_die;
      sigemptyset(&sa.sa_mask);
      sigaction(sig, &sa, nullptr);
    }
  });
}

int claim_slot(const fs::path& tmp) {
  const std::string& text = tmp.native();
  if (text.size() >= kPathMax) return -1;
  for (int k = 0; k < kSlots; ++k) {
    bool expected = false;
    if (!g_slots[k].used.load() && g_slots[k].used.compare_exchange_strong(expected, true)) {
      // The handler may read a half-copied path only if a signal arrives right now; it then
      // unlinks a name that does not exist, which is harmless. Mark after copying to avoid even
      // that.
      g_slots[k].used.store(false);
      std::memcpy(g_slots[k].path.data(), text.c_str(), text.size() + 1);
      g_slots[k].used.store(true);
      return k;
    }
  }
  return -1;
}

// Where the content of `path` goes. A symbolic link is followed to the file it names (hop by hop,
// relative targets against the link's folder) so that the file, not the link, is replaced in its
// own folder. A link through /proc (/dev/stdout, /dev/fd/N: an open descriptor, not a file name)
// and anything that exists and is neither a regular file nor a directory (a device, a FIFO, a
// socket) is written directly, as a stream.
struct Destination {
  fs::path file;
  bool direct = false;
};

Destination destination_of(const fs::path& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode) && !S_ISDIR(st.st_mode))
    return {path, true};
  fs::path p = path;
  for (int hop = 0; hop < 40; ++hop) {
    std::error_code ec;
    if (!fs::is_symlink(p, ec)) return {p, false};
    fs::path target = fs::read_symlink(p, ec);
    if (ec) return {p, false};
    if (target.is_relative()) target = p.parent_path() / target;
    target = target.lexically_normal();
    if (target.string().rfind("/proc/", 0) == 0) return {path, true};
    p = target;
  }
  throw Error("cannot write '" + path.string() + "': too many levels of symbolic links");
}

}  // namespace

AtomicFile::AtomicFile(fs::path path, bool sync) : path_(std::move(path)), sync_(sync) {
  static std::atomic<std::uint64_t> counter{0};
  std::error_code ec;
  if (fs::is_directory(path_, ec))
    throw Error("cannot write '" + path_.string() + "': it is a directory");
  const Destination where = destination_of(path_);
  if (where.direct) {
    // A device or a FIFO: opened as it is (never created, truncated or replaced).
    fd_ = ::open(path_.c_str(), O_WRONLY | O_NOCTTY | O_CLOEXEC);
    if (fd_ < 0) throw Error("cannot write '" + path_.string() + "': " + errno_text());
    direct_ = true;
    return;
  }
  target_ = where.file;
  tmp_ = target_.string() + ".tmp-" + std::to_string(::getpid()) + "-" +
         std::to_string(counter.fetch_add(1));
  install_handler_once();
  // The slot first, then the file: a signal between the two would otherwise leave the temporary
  // behind (the handler unlinking a name that does not exist yet is harmless).
  slot_ = claim_slot(tmp_);
  fd_ = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    const std::string reason = errno_text();
    discard();  // gives the slot back
    throw Error("cannot write '" + path_.string() + "': " + reason);
  }
}

AtomicFile::~AtomicFile() { discard(); }

void AtomicFile::discard() noexcept {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  if (!direct_ && !tmp_.empty() && !committed_) ::unlink(tmp_.c_str());
  if (slot_ >= 0) {
    g_slots[slot_].used.store(false);
    slot_ = -1;
  }
}

void AtomicFile::write(std::string_view data) {
  if (fd_ < 0) throw Error("'" + path_.string() + "' is already closed");
  buffer_.append(data);
  if (buffer_.size() >= (1u << 16)) flush_buffer();
}

void AtomicFile::flush_buffer() {
  const char* data = buffer_.data();
  std::size_t left = buffer_.size();
  while (left > 0) {
    const ssize_t n = ::write(fd_, data, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string why = errno_text();
      discard();
      throw Error("cannot write '" + path_.string() + "': " + why);
    }
    data += n;
    left -= static_cast<std::size_t>(n);
  }
  buffer_.clear();
}

void AtomicFile::close() {
  if (closed_) return;
  if (fd_ < 0) throw Error("'" + path_.string() + "' is already closed");
  flush_buffer();
  // A device or FIFO has no data to sync (fsync may fail there by design).
  if ((sync_ && !direct_ && ::fsync(fd_) != 0) || ::close(fd_) != 0) {
    const std::string why = errno_text();
    fd_ = -1;
    discard();
    throw Error("cannot write '" + path_.string() + "': " + why);
  }
  fd_ = -1;
  closed_ = true;
}

void AtomicFile::commit() {
  close();
  if (!direct_ && std::rename(tmp_.c_str(), target_.c_str()) != 0) {
    const std::string why = errno_text();
    discard();
    throw Error("cannot rename '" + tmp_.string() + "' to '" + target_.string() + "': " + why);
  }
  committed_ = true;
  discard();
}

void write_file_atomically(const fs::path& path, std::string_view content, bool sync) {
  AtomicFile file(path, sync);
  file.write(content);
  file.commit();
}

namespace {

// The <pid> of a name NAME.tmp-<pid>-<counter>, exactly as the constructor makes it, or nothing:
// a user's file that merely contains ".tmp-" is never taken for a temporary (nor removed as one).
std::optional<std::string> temporary_pid(const fs::path& path) {
  const std::string name = path.filename().string();
  const std::size_t at = name.rfind(".tmp-");
  if (at == std::string::npos || at == 0) return std::nullopt;
  const std::string rest = name.substr(at + 5);
  const std::size_t dash = rest.find('-');
  auto digits = [](const std::string& s) {
    return !s.empty() &&
           std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  if (dash == std::string::npos || !digits(rest.substr(0, dash)) || !digits(rest.substr(dash + 1)))
    return std::nullopt;
  return rest.substr(0, dash);
}

}  // namespace

bool is_atomic_temporary(const fs::path& path) { return temporary_pid(path).has_value(); }

bool is_stale_atomic_temporary(const fs::path& path) {
  const std::optional<std::string> pid_text = temporary_pid(path);
  if (!pid_text) return false;
  // More digits than any pid has: no process of this machine wrote it.
  if (pid_text->size() > 10) return true;
  const long long pid = std::stoll(*pid_text);
  if (pid <= 0 || pid > std::numeric_limits<pid_t>::max()) return true;
  if (pid == ::getpid()) return false;
  // kill(pid, 0) sends nothing: ESRCH says no such process; success or EPERM, a live one.
  return ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH;
}

void exit_130_on_interrupt() { install_handler_once(); }

}  // namespace fbrl::apps
