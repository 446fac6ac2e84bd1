// Terrain presets (terrains/<name>.json) and the per-route "params" overrides of a suite file, which
// go through the same field table.
#include "fuzz_target.h"

#include <cmath>
#include <stdexcept>

#include "core/json_reader.h"
#include "offroad/error.h"
#include "terrain/preset.h"

namespace offroad::fuzz::terrain_preset {

namespace {
// What every accepted preset must satisfy, whichever way it was read.
void check(const TerrainPreset& p) {
  const double cells = p.size_m / p.cell_m;
  if (!(std::isfinite(cells) && cells >= 8 && cells <= 4096))
    throw std::logic_error("accepted a preset with " + std::to_string(cells) + " cells per side");
  if (!(2 * p.edge_margin_m < p.size_m)) throw std::logic_error("accepted an edge margin past the map centre");
  for (const Range* r : {&p.hill_height_m, &p.ridge_length_m, &p.boulder_radius_m, &p.ditch_width_m})
    if (!(r->min <= r->max)) throw std::logic_error("accepted a range with min > max");
}
}  // namespace

int fuzz_one(const uint8_t* data, size_t size) {
  const std::string text = text_of(data, size);
  // as a preset file
  try {
    check(parse_terrain_preset("fuzz", text, "terrains/fuzz.json"));
  } catch (const InputError&) {
  }
  // as params overrides on two shipped presets
  std::optional<JsonDocument> doc;
  try {
    doc = JsonDocument::parse(text, "fuzz-suite.json");
  } catch (const InputError&) {
    return 0;
  }
  for (const char* base : {"flat", "hybrid"}) {
    try {
      const JsonField params(doc->json(), "fuzz-suite.json", "routes[0].terrain.params");
      check(load_terrain_preset(base, &params));
    } catch (const InputError&) {
    }
  }
  return 0;
}

}  // namespace offroad::fuzz::terrain_preset

OFFROAD_FUZZ_ENTRY(terrain_preset)
