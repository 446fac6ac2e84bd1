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

/// The canonical JSON text of a suite (stable key order and number formatting, so regenerated files
/// compare byte for byte).
std::string suite_to_json(const Suite& suite);

/// Regenerates every suite described in data_dir()/scenarios/generator.json into `out_dir`
/// (by default the data folder's scenarios/), returning the files written.
std::vector<std::filesystem::path> generate_suites(const std::filesystem::path& out_dir);

}  // namespace offroad
