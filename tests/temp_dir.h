// A fresh, empty folder for a test's files, under the build's test_tmp (OFFROAD_TEST_TMP, set by
// tests/CMakeLists.txt for every test executable).
#pragma once

#include <filesystem>
#include <string>

namespace offroad::test {

/// OFFROAD_TEST_TMP/<name>, emptied and created; `name` may hold slashes.
inline std::filesystem::path temp_dir(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(OFFROAD_TEST_TMP) / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace offroad::test
