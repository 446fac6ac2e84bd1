#include "core/paths.h"

#include <unistd.h>

#include <cstdlib>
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

void write_file_atomic(const fs::path& file, const std::string& content) {
  std::error_code ec;
  if (file.has_parent_path()) fs::create_directories(file.parent_path(), ec);
  const fs::path tmp = file.string() + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(file.string() + ": cannot write");
    out << content;
    out.flush();
    if (!out) throw InputError(file.string() + ": write failed");
  }
  fs::rename(tmp, file, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(file.string() + ": cannot rename temporary file into place");
  }
}

std::string read_file(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string() + ": cannot open file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace offroad
