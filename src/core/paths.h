// Where the project's data (models/, terrains/, scenarios/, baselines/) is found, and safe writes.
#pragma once

#include <filesystem>
#include <memory>
#include <ostream>
#include <string>
#include <string_view>

namespace offroad {

/// The data root. In order: $OFFROAD_DATA_DIR; <exe>/../share/offroad (an installed binary); the
/// source tree the binary was built from; the install prefix. Throws InputError if none has models/.
std::filesystem::path data_dir();
/// data_dir() / relative.
std::filesystem::path data_path(const std::string& relative);

/// Where a write to `file` lands, checked before anything is written: `file` itself, or, when `file`
/// is a symbolic link, the file it points to (so the link survives and its target is replaced).
/// Creates the parent folders. Throws InputError with the path and the system's reason when the
/// target exists and is not a regular file (a device, FIFO, socket or folder), when a folder cannot
/// be created, or when the folder cannot be written. Every file the project writes goes through it.
std::filesystem::path output_target(const std::filesystem::path& file);

/// Writes `content` to `file` atomically: a temporary file beside the target, written, fsynced and
/// closed with every call checked, then renamed over it, so a reader never sees a half-written file
/// and a failed write (a full disk) leaves the old file as it was. Only ever replaces a regular file
/// (output_target); keeps an existing file's permissions. Throws InputError naming the file and the
/// system's reason.
void write_file_atomic(const std::filesystem::path& file, const std::string& content);

/// A file that grows by appends, such as episodes.jsonl or training.csv: every write, fsync and
/// close is checked. A write that fails (a full disk) is undone to the last complete write, so what
/// is already in the file stays valid, and throws InputError naming the file and the reason.
class AppendFile {
 public:
  enum class Mode { truncate, append };
  /// Opens `file` (through output_target). Throws InputError if it cannot.
  AppendFile(const std::filesystem::path& file, Mode mode);
  ~AppendFile();
  AppendFile(const AppendFile&) = delete;
  AppendFile& operator=(const AppendFile&) = delete;

  /// Appends all of `text`, or nothing.
  void write(std::string_view text);
  /// fsync: what was written survives a crash of the machine.
  void sync();
  /// Syncs and closes; errors throw. The destructor closes without reporting.
  void close();
  bool is_open() const { return fd_ >= 0; }
  const std::filesystem::path& path() const { return file_; }

 private:
  [[noreturn]] void fail(const std::string& what, int error);
  std::filesystem::path file_;
  int fd_ = -1;
};

/// A text log written through an AppendFile (train.log): an std::ostream whose every flush reaches
/// the file, and whose write errors throw InputError out of the << that hit them.
class LogFile : public std::ostream {
 public:
  LogFile(const std::filesystem::path& file, AppendFile::Mode mode);
  ~LogFile() override;
  /// Flushes and closes; errors throw.
  void close();

 private:
  class Buffer;
  std::unique_ptr<Buffer> buffer_;
};
/// Reads a whole file; throws InputError naming it if it cannot be read.
std::string read_file(const std::filesystem::path& file);

}  // namespace offroad
