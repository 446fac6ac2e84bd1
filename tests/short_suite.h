// Short straight routes on a small flat map, which the PID tracker drives in a few simulated
// seconds: the tests' quick stand-in for a real suite, with records that differ from route to route.
#pragma once

#include <filesystem>
#include <string>

#include "core/paths.h"
#include "scenario/suite.h"

namespace offroad::test {

struct ShortSuite {
  std::string name = "short";
  int routes = 4;             ///< at most 6 fit side by side on the map
  double first_length = 10.5; ///< metres; route i is first_length + length_step * i long
  double length_step = 3.0;
  double time_limit_s = 12.0;
};

inline Suite short_suite(const ShortSuite& spec) {
  Suite suite{spec.name, "hybrid", {}};
  for (int i = 0; i < spec.routes; ++i) {
    Route r;
    r.id = "short-" + std::to_string(i + 1);
    r.category = "hybrid";
    r.terrain = {"flat", 1, {{"size_m", 64}, {"edge_margin_m", 4}}};
    const double y = -20.0 + 8.0 * i, length = spec.first_length + spec.length_step * i;
    r.start = {-15.0, y, 0.0};
    r.goal = {-15.0 + length, y};
    r.goal_radius = 1.5;
    r.time_limit_s = spec.time_limit_s;
    r.reference_path = {{-15.0, y}, {-15.0 + length / 2, y}, {-15.0 + length, y}};
    suite.routes.push_back(r);
  }
  return suite;
}

/// Writes short_suite(spec) to `file` and returns the file.
inline std::filesystem::path write_short_suite(const ShortSuite& spec, const std::filesystem::path& file) {
  write_file_atomic(file, suite_to_json(short_suite(spec)));
  return file;
}

}  // namespace offroad::test
