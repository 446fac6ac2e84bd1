// An eval of the short suite (tests/short_suite.h): the harness tests' quick run.
#pragma once

#include <filesystem>

#include "../short_suite.h"
#include "harness/evaluation.h"

namespace offroad {

/// Writes the four-route short suite into the test folder and returns its file.
inline std::filesystem::path write_short_suite() {
  const std::filesystem::path dir = std::filesystem::path(OFFROAD_TEST_TMP) / "resume";
  std::filesystem::create_directories(dir);
  return test::write_short_suite({"resume-short"}, dir / "short.json");
}

inline EvalConfig short_config(const std::filesystem::path& out) {
  EvalConfig config;
  config.controller = "pid";
  config.suite = write_short_suite().string();
  config.repeats = 2;
  config.seed = 11;
  config.jobs = 2;
  config.out_dir = out;
  config.progress = false;
  return config;
}

}  // namespace offroad
