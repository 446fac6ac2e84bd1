#include "terrain/preset.h"

#include <filesystem>
#include <functional>
#include <map>

#include "core/paths.h"
#include "offroad/error.h"

namespace offroad {

namespace {

using Setter = std::function<void(const JsonField&, TerrainPreset&)>;

Setter number(double TerrainPreset::*member, double min, double max) {
  return [=](const JsonField& f, TerrainPreset& p) { p.*member = f.number(min, max); };
}
Setter integer(int TerrainPreset::*member, int min, int max) {
  return [=](const JsonField& f, TerrainPreset& p) { p.*member = static_cast<int>(f.integer(min, max)); };
}
Setter range(Range TerrainPreset::*member, double min, double max) {
  return [=](const JsonField& f, TerrainPreset& p) {
    if (!f.is_array() || f.size() != 2) f.fail("expected [min, max]");
    const Range r{f.at(0).number(min, max), f.at(1).number(min, max)};
    if (r.min > r.max) f.fail("min is greater than max");
    p.*member = r;
  };
}

// The one table of preset fields: their names, types and allowed ranges. Preset files and params
// overrides both go through it, so they are validated identically.
const std::map<std::string, Setter>& fields() {
  static const std::map<std::string, Setter> table = {
      {"size_m", number(&TerrainPreset::size_m, 32.0, 2048.0)},
      {"cell_m", number(&TerrainPreset::cell_m, 0.25, 4.0)},
      {"edge_margin_m", number(&TerrainPreset::edge_margin_m, 0.0, 200.0)},
      {"noise_amplitude_m", number(&TerrainPreset::noise_amplitude_m, 0.0, 50.0)},
      {"noise_wavelength_m", number(&TerrainPreset::noise_wavelength_m, 4.0, 2048.0)},
      {"noise_octaves", integer(&TerrainPreset::noise_octaves, 1, 8)},
      {"noise_persistence", number(&TerrainPreset::noise_persistence, 0.0, 1.0)},
      {"region_size_m", number(&TerrainPreset::region_size_m, 0.0, 1024.0)},
      {"slope_region_share", number(&TerrainPreset::slope_region_share, 0.0, 1.0)},
      {"obstacle_region_share", number(&TerrainPreset::obstacle_region_share, 0.0, 1.0)},
      {"hill_count", integer(&TerrainPreset::hill_count, 0, 500)},
      {"hill_height_m", range(&TerrainPreset::hill_height_m, 0.0, 100.0)},
      {"hill_max_slope_deg", range(&TerrainPreset::hill_max_slope_deg, 1.0, 60.0)},
      {"valley_share", number(&TerrainPreset::valley_share, 0.0, 1.0)},
      {"ridge_count", integer(&TerrainPreset::ridge_count, 0, 200)},
      {"ridge_height_m", range(&TerrainPreset::ridge_height_m, 0.0, 100.0)},
      {"ridge_max_slope_deg", range(&TerrainPreset::ridge_max_slope_deg, 1.0, 60.0)},
      {"ridge_length_m", range(&TerrainPreset::ridge_length_m, 5.0, 2048.0)},
      {"boulder_count", integer(&TerrainPreset::boulder_count, 0, 5000)},
      {"boulder_radius_m", range(&TerrainPreset::boulder_radius_m, 0.1, 5.0)},
      {"boulder_burial", range(&TerrainPreset::boulder_burial, 0.0, 0.9)},
      {"log_count", integer(&TerrainPreset::log_count, 0, 2000)},
      {"log_radius_m", range(&TerrainPreset::log_radius_m, 0.05, 2.0)},
      {"log_length_m", range(&TerrainPreset::log_length_m, 0.5, 50.0)},
      {"fence_count", integer(&TerrainPreset::fence_count, 0, 1000)},
      {"fence_length_m", range(&TerrainPreset::fence_length_m, 1.0, 200.0)},
      {"fence_height_m", number(&TerrainPreset::fence_height_m, 0.1, 10.0)},
      {"fence_thickness_m", number(&TerrainPreset::fence_thickness_m, 0.02, 2.0)},
      {"wall_count", integer(&TerrainPreset::wall_count, 0, 1000)},
      {"wall_length_m", range(&TerrainPreset::wall_length_m, 1.0, 200.0)},
      {"wall_height_m", number(&TerrainPreset::wall_height_m, 0.1, 10.0)},
      {"wall_thickness_m", number(&TerrainPreset::wall_thickness_m, 0.05, 5.0)},
      {"obstacle_spacing_m", number(&TerrainPreset::obstacle_spacing_m, 0.0, 50.0)},
      {"ditch_count", integer(&TerrainPreset::ditch_count, 0, 500)},
      {"ditch_depth_m", range(&TerrainPreset::ditch_depth_m, 0.1, 10.0)},
      {"ditch_width_m", range(&TerrainPreset::ditch_width_m, 0.5, 20.0)},
      {"ditch_length_m", range(&TerrainPreset::ditch_length_m, 2.0, 1000.0)},
      {"ditch_crossing_m", number(&TerrainPreset::ditch_crossing_m, 0.0, 50.0)},
  };
  return table;
}

void apply(const JsonField& object, TerrainPreset& preset, bool allow_description) {
  std::vector<std::string> known;
  for (const auto& [name, setter] : fields()) known.push_back(name);
  if (allow_description) known.push_back("description");
  object.expect_only(known);
  for (const auto& [name, setter] : fields())
    if (auto f = object.find(name)) setter(*f, preset);
  if (allow_description)
    if (auto f = object.find("description")) preset.description = f->string();
}

// Checks that need several fields at once.
void check_consistent(const TerrainPreset& p, const JsonField& where) {
  const double cells = p.size_m / p.cell_m;
  if (std::abs(cells - std::round(cells)) > 1e-9) where.fail("size_m must be a whole multiple of cell_m");
  if (cells > 4096) where.fail("size_m / cell_m must be at most 4096 cells");
  if (2.0 * p.edge_margin_m >= p.size_m) where.fail("edge_margin_m must be less than half of size_m");
  if (p.slope_region_share + p.obstacle_region_share > 1.0 + 1e-12 && p.region_size_m > 0)
    where.fail("slope_region_share + obstacle_region_share must not exceed 1");
}

}  // namespace

TerrainPreset load_terrain_preset(const std::string& preset, const JsonField* params) {
  bool valid_name = !preset.empty();
  for (char c : preset) valid_name = valid_name && (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-');
  if (!valid_name) throw InputError("terrain preset \"" + preset + "\": not a preset name");
  const std::filesystem::path file = data_path("terrains/" + preset + ".json");
  if (!std::filesystem::exists(file))
    throw InputError("terrain preset \"" + preset + "\": no such preset (" + file.string() + ")");
  return parse_terrain_preset(preset, read_file(file), file.string(), params);
}

TerrainPreset parse_terrain_preset(const std::string& preset, const std::string& text, const std::string& file,
                                   const JsonField* params) {
  const JsonDocument doc = JsonDocument::parse(text, file);
  TerrainPreset p;
  p.name = preset;
  apply(doc.root(), p, true);
  check_consistent(p, doc.root());
  if (params) {
    apply(*params, p, false);
    check_consistent(p, *params);
  }
  return p;
}

TerrainPreset load_terrain_preset(const TerrainSpec& spec) {
  const JsonField params(spec.params, "terrain \"" + spec.preset + "\" (seed " + std::to_string(spec.seed) + ")",
                         "params");
  return load_terrain_preset(spec.preset, &params);
}

}  // namespace offroad
