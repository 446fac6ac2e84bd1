// Route suites: loading, saving and generating scenarios/<suite>.json.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "offroad/scenario.h"

namespace offroad {

/// Names of the suites found in data_dir()/scenarios, sorted (e.g. hybrid, obstacles, slopes, train).
std::vector<std::string> suite_names();

/// Loads a suite by name ("hybrid") or by path ("my/suite.json"). Throws InputError naming the file
/// and the field for anything malformed or out of range.
Suite load_suite(const std::string& name_or_path);

/// Parses the text of a suite file; `name` stands for the file in error messages. Same checks and
/// errors as load_suite (which reads the file and calls this).
Suite parse_suite(const std::string& text, const std::string& name);

/// The canonical JSON text of a suite (stable key order and number formatting, so regenerated files
/// compare byte for byte).
std::string suite_to_json(const Suite& suite);

/// Generates one suite described in data_dir()/scenarios/generator.json; with `max_routes` >= 0 only
/// its first routes (identical to the first routes of the full suite, since routes are drawn in order).
Suite generate_suite(const std::string& name, int max_routes = -1);

/// Regenerates every suite described in data_dir()/scenarios/generator.json into `out_dir`
/// (by default, empty, the data folder's scenarios/), returning the files written.
std::vector<std::filesystem::path> generate_suites(const std::filesystem::path& out_dir = {});

}  // namespace offroad
