// Every file the project writes goes through output_target, write_file_atomic, AppendFile or
// LogFile: only a regular file is ever replaced, a link is written through, and a write that fails
// (here: the file-size limit, as a full disk would) is reported and leaves what was written whole.
#include <gtest/gtest.h>

#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "../input_error_of.h"
#include "../temp_dir.h"
#include "core/paths.h"
#include "offroad/error.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;
using test::input_error_of;
using test::temp_dir;


// Runs `body` in a child process whose files may grow to at most `limit_bytes` (SIGXFSZ ignored, so
// a write past it fails with EFBIG as one on a full disk fails with ENOSPC); the child's exit code:
// 0 if body returned true.
int with_file_size_limit(rlim_t limit_bytes, const std::function<bool()>& body) {
  const pid_t pid = fork();
  if (pid == 0) {
    // the child never returns into the test runner, whatever happens
    bool passed = false;
    try {
      std::signal(SIGXFSZ, SIG_IGN);
      const rlimit limit{limit_bytes, limit_bytes};
      if (setrlimit(RLIMIT_FSIZE, &limit) != 0) _exit(3);
      passed = body();
    } catch (...) {
    }
    _exit(passed ? 0 : 1);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(OutputFiles, RefusesToReplaceAnythingButARegularFile) {
  const fs::path dir = temp_dir("output_files/kinds");
  // a FIFO
  ASSERT_EQ(mkfifo((dir / "fifo").c_str(), 0644), 0);
  std::string why = input_error_of([&] { write_file_atomic(dir / "fifo", "x"); });
  EXPECT_NE(why.find((dir / "fifo").string()), std::string::npos) << why;
  EXPECT_NE(why.find("a FIFO"), std::string::npos) << why;
  EXPECT_TRUE(fs::is_fifo(dir / "fifo"));
  // a folder
  fs::create_directories(dir / "folder");
  why = input_error_of([&] { write_file_atomic(dir / "folder", "x"); });
  EXPECT_NE(why.find("a folder"), std::string::npos) << why;
  EXPECT_TRUE(fs::is_directory(dir / "folder"));
  // a socket
  const int sock = socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  const std::string socket_path = (dir / "sock").string();
  ASSERT_LT(socket_path.size(), sizeof address.sun_path);
  socket_path.copy(address.sun_path, socket_path.size());
  ASSERT_EQ(bind(sock, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
  why = input_error_of([&] { AppendFile(dir / "sock", AppendFile::Mode::append); });
  EXPECT_NE(why.find("a socket"), std::string::npos) << why;
  close(sock);
  EXPECT_TRUE(fs::is_socket(dir / "sock"));
  // a character device (a copy of /dev/null's node in the test folder; needs root)
  if (mknod((dir / "null").c_str(), S_IFCHR | 0666, makedev(1, 3)) == 0) {
    why = input_error_of([&] { write_file_atomic(dir / "null", "x"); });
    EXPECT_NE(why.find("a character device"), std::string::npos) << why;
    EXPECT_TRUE(fs::is_character_file(dir / "null"));
    // and through a link to it
    fs::create_symlink(dir / "null", dir / "to-null");
    why = input_error_of([&] { write_file_atomic(dir / "to-null", "x"); });
    EXPECT_NE(why.find("a character device"), std::string::npos) << why;
    EXPECT_TRUE(fs::is_character_file(dir / "null"));
  }
  // no temporary file is left behind by any refusal
  for (const auto& entry : fs::directory_iterator(dir))
    EXPECT_EQ(entry.path().filename().string().find(".tmp."), std::string::npos) << entry.path();
}

TEST(OutputFiles, WritesThroughALinkToItsTarget) {
  const fs::path dir = temp_dir("output_files/links");
  write_file_atomic(dir / "target.txt", "old");
  fs::create_symlink("target.txt", dir / "link.txt");  // relative, as users make them
  write_file_atomic(dir / "link.txt", "new");
  EXPECT_TRUE(fs::is_symlink(dir / "link.txt"));
  EXPECT_EQ(read_file(dir / "target.txt"), "new");
  // a dangling link: its target is created
  fs::create_symlink(dir / "sub" / "made.txt", dir / "dangling.txt");
  write_file_atomic(dir / "dangling.txt", "made");
  EXPECT_TRUE(fs::is_symlink(dir / "dangling.txt"));
  EXPECT_EQ(read_file(dir / "sub" / "made.txt"), "made");
  // appends go through the link too
  {
    AppendFile log(dir / "link.txt", AppendFile::Mode::append);
    log.write("+1");
    log.close();
  }
  EXPECT_EQ(read_file(dir / "target.txt"), "new+1");
}

TEST(OutputFiles, KeepsTheModeOfAReplacedFile) {
  const fs::path dir = temp_dir("output_files/mode");
  write_file_atomic(dir / "f", "a");
  fs::permissions(dir / "f", fs::perms::owner_read | fs::perms::owner_write);
  write_file_atomic(dir / "f", "b");
  EXPECT_EQ(fs::status(dir / "f").permissions() & fs::perms::all, fs::perms::owner_read | fs::perms::owner_write);
}

TEST(OutputFiles, AFolderThatCannotBeMadeNamesThePathAndTheReason) {
  const fs::path dir = temp_dir("output_files/parent");
  write_file_atomic(dir / "plain", "a file where a folder is wanted");
  const std::string why = input_error_of([&] { write_file_atomic(dir / "plain" / "sub" / "x.json", "{}"); });
  EXPECT_NE(why.find((dir / "plain" / "sub" / "x.json").string()), std::string::npos) << why;
  EXPECT_NE(why.find("cannot create the folder"), std::string::npos) << why;
}

TEST(OutputFiles, AFailedAtomicWriteLeavesTheOldFileAndNoTemporary) {
  const fs::path dir = temp_dir("output_files/atomic");
  write_file_atomic(dir / "f.json", "old content");
  const int code = with_file_size_limit(4096, [&] {
    const std::string why = input_error_of([&] { write_file_atomic(dir / "f.json", std::string(10000, 'x')); });
    return why.find("f.json: write failed: File too large") != std::string::npos;
  });
  EXPECT_EQ(code, 0);
  EXPECT_EQ(read_file(dir / "f.json"), "old content");
  for (const auto& entry : fs::directory_iterator(dir)) EXPECT_EQ(entry.path().filename(), "f.json");
}

TEST(OutputFiles, AFailedAppendIsUndoneSoTheFileHoldsWholeLines) {
  const fs::path dir = temp_dir("output_files/append");
  const std::string line(300, 'r');
  const int code = with_file_size_limit(1000, [&] {
    AppendFile file(dir / "log.jsonl", AppendFile::Mode::truncate);
    for (int i = 0; i < 3; ++i) file.write(line + "\n");  // 903 bytes
    const std::string why = input_error_of([&] { file.write(line + "\n"); });
    return why.find("log.jsonl: write failed: File too large") != std::string::npos && !file.is_open();
  });
  EXPECT_EQ(code, 0);
  // the fourth line was cut at the limit, then taken back
  EXPECT_EQ(read_file(dir / "log.jsonl"), line + "\n" + line + "\n" + line + "\n");
}

TEST(OutputFiles, ALogFileWriteErrorThrowsFromTheStream) {
  const fs::path dir = temp_dir("output_files/logfile");
  const int code = with_file_size_limit(100, [&] {
    LogFile log(dir / "train.log", AppendFile::Mode::truncate);
    log << "first line" << std::endl;
    const std::string why = input_error_of([&] { log << std::string(200, 'x') << std::endl; });
    return why.find("train.log: write failed") != std::string::npos;
  });
  EXPECT_EQ(code, 0);
  EXPECT_EQ(read_file(dir / "train.log"), "first line\n");
}

}  // namespace
}  // namespace offroad
