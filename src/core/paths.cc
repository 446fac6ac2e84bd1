#include "core/paths.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <system_error>

#include "offroad/error.h"

namespace offroad {

namespace fs = std::filesystem;

namespace {
bool has_data(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p / "models", ec) && fs::is_directory(p / "scenarios", ec);
}
}  // namespace

fs::path data_dir() {
  static const fs::path dir = [] {
    if (const char* env = std::getenv("OFFROAD_DATA_DIR"); env && *env) {
      if (!has_data(env)) throw InputError(std::string("OFFROAD_DATA_DIR=") + env + ": no models/ and scenarios/ there");
      return fs::path(env);
    }
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) {
      const fs::path installed = exe.parent_path().parent_path() / "share" / "offroad";
      if (has_data(installed)) return installed;
    }
    if (has_data(OFFROAD_SOURCE_DATA_DIR)) return fs::path(OFFROAD_SOURCE_DATA_DIR);
    if (has_data(OFFROAD_INSTALL_DATA_DIR)) return fs::path(OFFROAD_INSTALL_DATA_DIR);
    throw InputError("cannot find offroad data (models/, scenarios/): set OFFROAD_DATA_DIR");
  }();
  return dir;
}

fs::path data_path(const std::string& relative) { return data_dir() / relative; }

namespace {
const char* kind_of(const fs::file_status& status) {
  switch (status.type()) {
    case fs::file_type::directory: return "a folder";
    case fs::file_type::character: return "a character device";
    case fs::file_type::block: return "a block device";
    case fs::file_type::fifo: return "a FIFO";
    case fs::file_type::socket: return "a socket";
    default: return "not a regular file";
  }
}

std::string system_reason(int error) { return std::strerror(error); }

// Writes all of `size` bytes; false with errno set when a write fails.
bool write_all(int fd, const char* bytes, size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, bytes, size);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return false;
    if (n == 0) {
      errno = EIO;
      return false;
    }
    bytes += n;
    size -= static_cast<size_t>(n);
  }
  return true;
}

// The rename is durable only once the folder's entry is: best effort, since some file systems
// refuse fsync on a folder (EINVAL) and the file's own data is already synced.
void sync_folder(const fs::path& folder) {
  const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}
}  // namespace

fs::path output_target(const fs::path& file) {
  if (file.empty()) throw InputError("an output path is empty");
  fs::path target = file;
  std::error_code ec;
  // a link is written through to the file it ends at, which may not exist yet (a dangling link)
  for (int hops = 0; fs::is_symlink(fs::symlink_status(target, ec)); ++hops) {
    if (hops == 40) throw InputError(file.string() + ": too many levels of symbolic links");
    const fs::path to = fs::read_symlink(target, ec);
    if (ec) throw InputError(file.string() + ": cannot read the symbolic link: " + ec.message());
    target = to.is_absolute() ? to : target.parent_path() / to;
  }
  const fs::file_status status = fs::symlink_status(target, ec);
  if (fs::exists(status) && !fs::is_regular_file(status))
    throw InputError(file.string() + (target == file ? "" : " (-> " + target.string() + ")") + ": " +
                     kind_of(status) + ", not a regular file; refusing to write over it");
  const fs::path folder = target.has_parent_path() ? target.parent_path() : fs::path(".");
  fs::create_directories(folder, ec);
  if (ec) throw InputError(file.string() + ": cannot create the folder " + folder.string() + ": " + ec.message());
  if (!fs::is_directory(folder, ec))
    throw InputError(file.string() + ": " + folder.string() + " is not a folder");
  if (::access(folder.c_str(), W_OK) != 0)
    throw InputError(file.string() + ": cannot write in the folder " + folder.string() + ": " + system_reason(errno));
  return target;
}

void write_file_atomic(const fs::path& file, const std::string& content) {
  static std::atomic<unsigned> counter{0};
  const fs::path target = output_target(file);
  // unique per call, so two threads writing one file never share a temporary
  const fs::path tmp =
      target.string() + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter.fetch_add(1));
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (fd < 0) throw InputError(file.string() + ": cannot write: " + system_reason(errno));
  const auto fail = [&](const std::string& what, int error) {
    ::unlink(tmp.c_str());
    throw InputError(file.string() + ": " + what + ": " + system_reason(error) + " (the file is unchanged)");
  };
  struct stat old {};
  if (::stat(target.c_str(), &old) == 0 && ::fchmod(fd, old.st_mode & 07777) != 0) {
    const int error = errno;
    ::close(fd);
    fail("cannot keep its permissions", error);
  }
  if (!write_all(fd, content.data(), content.size())) {
    const int error = errno;
    ::close(fd);
    fail("write failed", error);
  }
  if (::fsync(fd) != 0) {
    const int error = errno;
    ::close(fd);
    fail("fsync failed", error);
  }
  if (::close(fd) != 0) fail("close failed", errno);
  if (::rename(tmp.c_str(), target.c_str()) != 0) fail("cannot rename the temporary file into place", errno);
  sync_folder(target.has_parent_path() ? target.parent_path() : fs::path("."));
}

AppendFile::AppendFile(const fs::path& file, Mode mode) : file_(file) {
  const fs::path target = output_target(file);
  // O_APPEND in both modes: the end of the file is where an undone write truncates back to
  const int flags = O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC | (mode == Mode::truncate ? O_TRUNC : 0);
  fd_ = ::open(target.c_str(), flags, 0666);
  if (fd_ < 0) throw InputError(file_.string() + ": cannot open for writing: " + system_reason(errno));
}

AppendFile::~AppendFile() {
  if (fd_ >= 0) ::close(fd_);
}

void AppendFile::fail(const std::string& what, int error) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  throw InputError(file_.string() + ": " + what + ": " + system_reason(error));
}

void AppendFile::write(std::string_view text) {
  OFFROAD_CHECK(fd_ >= 0, file_.string() + ": write after close");
  const off_t before = ::lseek(fd_, 0, SEEK_END);
  if (write_all(fd_, text.data(), text.size())) return;
  const int error = errno;
  // a part written before the failure would be a torn line: take it back (should even that fail,
  // read_episode_log drops a last line without its newline)
  const int undone = before >= 0 ? ::ftruncate(fd_, before) : 0;
  static_cast<void>(undone);
  fail("write failed", error);
}

void AppendFile::sync() {
  OFFROAD_CHECK(fd_ >= 0, file_.string() + ": sync after close");
  if (::fsync(fd_) != 0) fail("fsync failed", errno);
}

void AppendFile::close() {
  if (fd_ < 0) return;
  sync();
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) {
    const int error = errno;
    throw InputError(file_.string() + ": close failed: " + system_reason(error));
  }
}

// Collects text until a flush (std::endl) or 64 KB, then appends it; a failed append throws, which
// the stream rethrows because LogFile sets exceptions(badbit).
class LogFile::Buffer : public std::streambuf {
 public:
  Buffer(const fs::path& file, AppendFile::Mode mode) : file_(file, mode) {}
  void close() {
    flush_text();
    file_.close();
  }

 protected:
  int_type overflow(int_type c) override {
    if (traits_type::eq_int_type(c, traits_type::eof())) return traits_type::not_eof(c);
    text_ += traits_type::to_char_type(c);
    if (text_.size() >= kLimit) flush_text();
    return c;
  }
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    text_.append(s, static_cast<size_t>(n));
    if (text_.size() >= kLimit) flush_text();
    return n;
  }
  int sync() override {
    flush_text();
    return 0;
  }

 private:
  static constexpr size_t kLimit = 1 << 16;
  void flush_text() {
    if (text_.empty() || !file_.is_open()) return;
    file_.write(text_);
    text_.clear();
  }
  AppendFile file_;
  std::string text_;
};

LogFile::LogFile(const fs::path& file, AppendFile::Mode mode)
    : std::ostream(nullptr), buffer_(std::make_unique<Buffer>(file, mode)) {
  rdbuf(buffer_.get());
  exceptions(std::ios::badbit);
}

LogFile::~LogFile() {
  try {
    buffer_->close();
  } catch (const std::exception&) {
    // a destructor cannot report; close() is the checked way to end the log
  }
}

void LogFile::close() { buffer_->close(); }

std::string read_file(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string() + ": cannot open file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace offroad
