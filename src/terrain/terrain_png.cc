// write_terrain_png: the terrain map (terrain_map.h) of the whole heightmap, as a PNG file.
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "core/paths.h"
#include "offroad/error.h"
#include "terrain/generator.h"
#include "terrain/terrain_map.h"

namespace offroad {

void write_terrain_png(const Terrain& terrain, const Route* route, const std::filesystem::path& file,
                       double pixels_per_metre) {
  if (!(pixels_per_metre > 0.05 && pixels_per_metre <= 20))
    throw InputError("write_terrain_png: pixels_per_metre " + std::to_string(pixels_per_metre) + " out of range (0.05, 20]");
  TerrainMapOptions options;
  options.pixels_per_metre = pixels_per_metre;
  const TerrainMap map = render_terrain_map(terrain, route, options);
  std::vector<uchar> png;
  if (!cv::imencode(".png", map.image, png)) throw InputError(file.string() + ": cannot encode PNG");
  write_file_atomic(file, std::string(png.begin(), png.end()));
}

}  // namespace offroad
