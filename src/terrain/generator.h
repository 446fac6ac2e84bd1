// Procedural terrain: presets (terrains/<name>.json) + seed + overrides -> Terrain.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "offroad/scenario.h"
#include "offroad/terrain.h"

namespace offroad {

/// Names of the presets found in data_dir()/terrains, sorted.
std::vector<std::string> terrain_preset_names();

/// Generates the terrain a spec describes. Deterministic: the same spec gives bit-identical output.
/// Throws InputError for an unknown preset or a bad parameter (naming the preset file and field).
Terrain generate_terrain(const TerrainSpec& spec);

/// Writes a top-down shaded-relief PNG of the terrain with its obstacles; if `route` is given, its
/// reference path, start and goal are drawn too. `pixels_per_metre` scales the image.
void write_terrain_png(const Terrain& terrain, const Route* route, const std::filesystem::path& file,
                       double pixels_per_metre = 3.0);

}  // namespace offroad
