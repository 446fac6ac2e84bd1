// Terrain presets: the parameters of the procedural generator, read from terrains/<name>.json.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "core/json_reader.h"
#include "offroad/scenario.h"

namespace offroad {

/// A closed interval [min, max]; written in preset files as a two-element array.
struct Range {
  double min = 0.0;
  double max = 0.0;
};

/// Every field of a terrain preset (docs/terrain.md documents each one). A field missing from the
/// preset file keeps the default below; TerrainSpec::params overrides fields by the same names.
struct TerrainPreset {
  std::string name;
  std::string description;
  // map
  double size_m = 256.0;            ///< side of the square map, centred on the origin
  double cell_m = 1.0;              ///< grid spacing
  double edge_margin_m = 12.0;      ///< no features (and no routes) this close to the map edge
  // rolling ground: fractal gradient noise
  double noise_amplitude_m = 1.0;
  double noise_wavelength_m = 96.0;
  int noise_octaves = 5;
  double noise_persistence = 0.45;
  // hybrid regions: square tiles that each allow slope features, obstacles, or neither
  double region_size_m = 0.0;       ///< 0: one region everywhere that allows everything
  double slope_region_share = 1.0;
  double obstacle_region_share = 0.0;
  // slope features: Gaussian hills / valleys and long ridges, sized by their steepest slope
  int hill_count = 0;
  Range hill_height_m{8.0, 16.0};
  Range hill_max_slope_deg{25.0, 38.0};
  double valley_share = 0.3;        ///< share of hills that are depressions instead
  int ridge_count = 0;
  Range ridge_height_m{6.0, 12.0};
  Range ridge_max_slope_deg{25.0, 38.0};
  Range ridge_length_m{60.0, 140.0};
  // obstacles
  int boulder_count = 0;
  Range boulder_radius_m{0.5, 1.4};
  Range boulder_burial{0.15, 0.4};  ///< share of the diameter below ground
  int log_count = 0;
  Range log_radius_m{0.2, 0.4};
  Range log_length_m{4.0, 10.0};
  int fence_count = 0;
  Range fence_length_m{8.0, 20.0};
  double fence_height_m = 1.3;
  double fence_thickness_m = 0.12;
  int wall_count = 0;
  Range wall_length_m{5.0, 12.0};
  double wall_height_m = 1.6;
  double wall_thickness_m = 0.4;
  double obstacle_spacing_m = 1.5;  ///< minimum footprint gap between obstacles
  // ditches carved into the heightfield
  int ditch_count = 0;
  Range ditch_depth_m{1.0, 2.0};
  Range ditch_width_m{2.0, 4.0};
  Range ditch_length_m{25.0, 60.0};
  double ditch_crossing_m = 0.0;    ///< width of a filled gap in each ditch (0: no crossing)
};

/// Loads terrains/<preset>.json and applies `params` overrides (reported as `params_file: params_path`
/// in errors). Throws InputError naming the file and field for unknown fields or bad values.
TerrainPreset load_terrain_preset(const std::string& preset, const JsonField* params = nullptr);

/// The same from the text of a preset file (`file` names it in errors), for callers that hold the
/// text already; load_terrain_preset reads terrains/<preset>.json and calls this.
TerrainPreset parse_terrain_preset(const std::string& preset, const std::string& text, const std::string& file,
                                   const JsonField* params = nullptr);

/// The preset a spec describes (its file plus the spec's params).
TerrainPreset load_terrain_preset(const TerrainSpec& spec);

}  // namespace offroad
