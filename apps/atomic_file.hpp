// Every file a command of `fbrl` writes goes through this header: the content is written to a
// temporary file in the same folder, then renamed onto the target (atomic on POSIX file
// systems). A reader, an interrupted command or a full disk never leaves half a file at the
// target name: on an error the temporary file is removed, and on SIGINT/SIGTERM (when the
// program has not installed its own handler) it is removed and the process exits with 130, as an
// interrupted `fbrl run` does.
//
// Targets that are not regular files are never replaced: a symbolic link is followed, and the
// file it leads to is replaced atomically in that file's folder (the link stays a link); a
// device (/dev/null, /dev/full), a FIFO, a socket or a link through /proc (/dev/stdout,
// /dev/fd/N) is opened and written directly, as a stream, with no temporary file (a write error
// such as /dev/full's is still an error naming the path).
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace fbrl::apps {

/// A file being written: write() appends (buffered), commit() makes it appear at `path`. Without
/// commit() (an exception, an early return) the destructor removes the temporary file, and the
/// target is left as it was. Throws fbrl::Error naming the file on any write failure.
class AtomicFile {
 public:
  /// With `sync`, the data reach the disk before the rename.
  explicit AtomicFile(std::filesystem::path path, bool sync = false);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  void write(std::string_view data);
  /// Writes out what is buffered and closes the temporary file (throws on a write error); the
  /// target is not touched yet. Lets a command that writes several files finish them all before
  /// it commits any.
  void close();
  /// close(), then the rename onto the target.
  void commit();
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

 private:
  void flush_buffer();
  void discard() noexcept;

  std::filesystem::path path_;
  std::filesystem::path target_;  // the file replaced: path_, or the file its symlinks lead to
  std::filesystem::path tmp_;
  bool sync_;
  bool direct_ = false;  // a device, FIFO or descriptor link: written in place, as a stream
  bool closed_ = false;
  bool committed_ = false;
  int fd_ = -1;
  int slot_ = -1;  // entry in the table the signal handler cleans up
  std::string buffer_;
};

/// `content` written to `path` through an AtomicFile.
void write_file_atomically(const std::filesystem::path& path, std::string_view content,
                           bool sync = false);

/// Makes SIGINT and SIGTERM exit with 130 (removing the temporary files being written), where
/// the program left the default: for a command that writes to stdout and has no AtomicFile.
void exit_130_on_interrupt();

/// True for a name an AtomicFile gives its temporary file: NAME.tmp-<pid>-<counter>, nothing else.
[[nodiscard]] bool is_atomic_temporary(const std::filesystem::path& path);

/// True for an AtomicFile temporary whose writer is gone: no process of this machine has the pid
/// in its name (a process killed with kill -9 leaves such a file). A temporary of this process or
/// of any live one is never stale, whoever asks, so removing the stale ones cannot break a write
/// in progress on this machine (a writer on another machine sharing the folder is kept out by the
/// folder's lock instead).
[[nodiscard]] bool is_stale_atomic_temporary(const std::filesystem::path& path);

}  // namespace fbrl::apps
