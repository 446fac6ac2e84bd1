// Where the project's data (models/, terrains/, scenarios/, baselines/) is found, and safe writes.
#pragma once

#include <filesystem>
#include <string>

namespace offroad {

/// The data root. In order: $OFFROAD_DATA_DIR; <exe>/../share/offroad (an installed binary); the
/// source tree the binary was built from; the install prefix. Throws InputError if none has models/.
std::filesystem::path data_dir();
/// data_dir() / relative.
std::filesystem::path data_path(const std::string& relative);

/// Writes `content` to `file` atomically: a temporary file in the same folder, flushed, then renamed,
/// so a reader never sees a half-written file. Creates parent folders.
void write_file_atomic(const std::filesystem::path& file, const std::string& content);
/// Reads a whole file; throws InputError naming it if it cannot be read.
std::string read_file(const std::filesystem::path& file);

}  // namespace offroad
