// Procedural terrain: fractal gradient noise, then slope features (hills, valleys, ridges), then
// ditches carved into the heights, then obstacles placed on the final ground.
//
// Every feature class draws from its own random stream (derive_seed(seed, {class})), so changing
// one count in a preset leaves the other features of the same seed where they were.
#include "terrain/generator.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>

#include "core/paths.h"
#include "core/random.h"
#include "offroad/error.h"
#include "terrain/preset.h"

namespace offroad {

namespace {

constexpr double kDeg = M_PI / 180.0;
// For z = h exp(-d^2 / 2 s^2) the steepest slope is h / s * exp(-1/2) at d = s.
constexpr double kGaussSlope = 0.60653065971263342;

// 2-D gradient (Perlin-style) noise on a unit lattice, hashed from a seed instead of a permutation
// table so every seed is its own field.
class GradientNoise {
 public:
  explicit GradientNoise(uint64_t seed) : seed_(seed) {}
  double operator()(double x, double y) const {
    const double fx = std::floor(x), fy = std::floor(y);
    const int64_t ix = static_cast<int64_t>(fx), iy = static_cast<int64_t>(fy);
    const double tx = x - fx, ty = y - fy;
    const double n00 = corner(ix, iy, tx, ty), n10 = corner(ix + 1, iy, tx - 1, ty);
    const double n01 = corner(ix, iy + 1, tx, ty - 1), n11 = corner(ix + 1, iy + 1, tx - 1, ty - 1);
    const double u = fade(tx), v = fade(ty);
    return (1 - v) * ((1 - u) * n00 + u * n10) + v * ((1 - u) * n01 + u * n11);
  }

 private:
  static double fade(double t) { return t * t * t * (t * (t * 6 - 15) + 10); }
  double corner(int64_t ix, int64_t iy, double dx, double dy) const {
    uint64_t h = seed_ ^ (static_cast<uint64_t>(ix) * 0x9e3779b97f4a7c15ULL) ^
                 (static_cast<uint64_t>(iy) * 0xc2b2ae3d27d4eb4fULL);
    h = splitmix64(h);
    // eight unit gradients, every 45 degrees
    static constexpr double gx[8] = {1, 0.70710678118654752, 0, -0.70710678118654752, -1, -0.70710678118654752, 0, 0.70710678118654752};
    static constexpr double gy[8] = {0, 0.70710678118654752, 1, 0.70710678118654752, 0, -0.70710678118654752, -1, -0.70710678118654752};
    const int g = static_cast<int>(h >> 61);
    return gx[g] * dx + gy[g] * dy;
  }
  uint64_t seed_;
};

enum class Region { everything, slopes, obstacles, easy };

// The hybrid layout: square tiles, each allowing slope features, obstacles, or neither. Exact
// shares (rounded) are shuffled over the tiles so every hybrid map has every kind of region.
class RegionMap {
 public:
  RegionMap(const TerrainPreset& p, Rng& rng) : half_(p.size_m / 2) {
    if (p.region_size_m <= 0) return;
    tile_ = p.region_size_m;
    n_ = static_cast<int>(std::ceil(p.size_m / tile_ - 1e-9));
    const int total = n_ * n_;
    const int slopes = static_cast<int>(std::lround(p.slope_region_share * total));
    const int obstacles = std::min(total - slopes, static_cast<int>(std::lround(p.obstacle_region_share * total)));
    tiles_.assign(total, Region::easy);
    std::fill_n(tiles_.begin(), slopes, Region::slopes);
    std::fill_n(tiles_.begin() + slopes, obstacles, Region::obstacles);
    for (int i = total - 1; i > 0; --i) std::swap(tiles_[i], tiles_[rng.below(i + 1)]);
  }
  Region at(double x, double y) const {
    if (tiles_.empty()) return Region::everything;
    const int ix = std::clamp(static_cast<int>((x + half_) / tile_), 0, n_ - 1);
    const int iy = std::clamp(static_cast<int>((y + half_) / tile_), 0, n_ - 1);
    return tiles_[iy * n_ + ix];
  }
  bool allows(double x, double y, Region wanted) const {
    const Region r = at(x, y);
    return r == Region::everything || r == wanted;
  }

 private:
  double half_;
  double tile_ = 0;
  int n_ = 0;
  std::vector<Region> tiles_;
};

double sample(Rng& rng, const Range& r) { return r.min == r.max ? r.min : rng.uniform(r.min, r.max); }

// A raised-cosine step: 1 for t <= a, 0 for t >= 1.
double taper(double t, double a) {
  if (t <= a) return 1.0;
  if (t >= 1.0) return 0.0;
  return 0.5 * (1.0 + std::cos(M_PI * (t - a) / (1.0 - a)));
}

class Builder {
 public:
  Builder(const TerrainPreset& p, uint64_t seed) : p_(p), seed_(seed) {
    Heightmap& h = terrain_.heightmap;
    h.cell = p.cell_m;
    h.nx = h.ny = static_cast<int>(std::lround(p.size_m / p.cell_m)) + 1;
    h.x0 = h.y0 = -p.size_m / 2;
    h.z.assign(static_cast<size_t>(h.nx) * h.ny, 0.0f);
    height_.assign(h.z.size(), 0.0);
    carve_.assign(h.z.size(), 0.0);
    terrain_.preset = p.name;
    terrain_.seed = seed;
  }

  Terrain build() {
    Rng region_rng(derive_seed(seed_, {hash_name("regions")}));
    const RegionMap regions(p_, region_rng);
    add_noise();
    add_hills(regions);
    add_ridges(regions);
    add_ditches(regions);
    Heightmap& h = terrain_.heightmap;
    for (size_t i = 0; i < h.z.size(); ++i) h.z[i] = static_cast<float>(height_[i] - carve_[i]);
    add_boulders(regions);
    add_logs(regions);
    add_thin_boxes(regions, "fence", p_.fence_count, p_.fence_length_m, p_.fence_height_m, p_.fence_thickness_m);
    add_thin_boxes(regions, "wall", p_.wall_count, p_.wall_length_m, p_.wall_height_m, p_.wall_thickness_m);
    return std::move(terrain_);
  }

 private:
  const Heightmap& hm() const { return terrain_.heightmap; }
  double x_of(int ix) const { return hm().x0 + ix * hm().cell; }
  double y_of(int iy) const { return hm().y0 + iy * hm().cell; }

  // Visits the samples inside a world-frame box.
  template <class F>
  void for_box(double xmin, double xmax, double ymin, double ymax, F f) {
    const Heightmap& h = hm();
    const int ix0 = std::max(0, static_cast<int>(std::floor((xmin - h.x0) / h.cell)));
    const int ix1 = std::min(h.nx - 1, static_cast<int>(std::ceil((xmax - h.x0) / h.cell)));
    const int iy0 = std::max(0, static_cast<int>(std::floor((ymin - h.y0) / h.cell)));
    const int iy1 = std::min(h.ny - 1, static_cast<int>(std::ceil((ymax - h.y0) / h.cell)));
    for (int iy = iy0; iy <= iy1; ++iy)
      for (int ix = ix0; ix <= ix1; ++ix) f(static_cast<size_t>(iy) * h.nx + ix, x_of(ix), y_of(iy));
  }

  // A uniformly drawn point at least `margin` inside the map in a region that allows `wanted`.
  std::optional<Vec2> place(Rng& rng, const RegionMap& regions, Region wanted, double margin) {
    const double lim = p_.size_m / 2 - margin;
    if (lim <= 0) return std::nullopt;
    for (int attempt = 0; attempt < 200; ++attempt) {
      const Vec2 c{rng.uniform(-lim, lim), rng.uniform(-lim, lim)};
      if (regions.allows(c.x, c.y, wanted)) return c;
    }
    return std::nullopt;
  }

  void add_noise() {
    if (p_.noise_amplitude_m <= 0) return;
    std::vector<GradientNoise> octaves;
    std::vector<double> amplitude, frequency, offset;
    double a = 1.0, f = 1.0 / p_.noise_wavelength_m, total = 0.0;
    Rng rng(derive_seed(seed_, {hash_name("noise")}));
    for (int k = 0; k < p_.noise_octaves; ++k) {
      octaves.emplace_back(rng.next_u64());
      amplitude.push_back(a);
      frequency.push_back(f);
      offset.push_back(rng.uniform(0.0, 1024.0));
      total += a;
      a *= p_.noise_persistence;
      f *= 2.0;
    }
    // gradient noise rarely leaves [-0.5, 0.5], so the amplitude is roughly the peak height
    const double scale = 2.0 * p_.noise_amplitude_m / total;
    const Heightmap& h = hm();
    for (int iy = 0; iy < h.ny; ++iy)
      for (int ix = 0; ix < h.nx; ++ix) {
        double z = 0.0;
        for (size_t k = 0; k < octaves.size(); ++k)
          z += amplitude[k] * octaves[k](x_of(ix) * frequency[k] + offset[k], y_of(iy) * frequency[k] + offset[k]);
        height_[static_cast<size_t>(iy) * h.nx + ix] += scale * z;
      }
  }

  void add_hills(const RegionMap& regions) {
    Rng rng(derive_seed(seed_, {hash_name("hills")}));
    for (int i = 0; i < p_.hill_count; ++i) {
      const double height = sample(rng, p_.hill_height_m);
      const double slope = sample(rng, p_.hill_max_slope_deg) * kDeg;
      const double sign = rng.uniform() < p_.valley_share ? -1.0 : 1.0;
      const auto c = place(rng, regions, Region::slopes, p_.edge_margin_m);
      if (!c || height <= 0) continue;
      const double sigma = kGaussSlope * height / std::tan(slope);
      const double r = 3.0 * sigma;
      for_box(c->x - r, c->x + r, c->y - r, c->y + r, [&](size_t k, double x, double y) {
        const double d2 = (x - c->x) * (x - c->x) + (y - c->y) * (y - c->y);
        height_[k] += sign * height * std::exp(-d2 / (2 * sigma * sigma));
      });
    }
  }

  void add_ridges(const RegionMap& regions) {
    Rng rng(derive_seed(seed_, {hash_name("ridges")}));
    for (int i = 0; i < p_.ridge_count; ++i) {
      const double height = sample(rng, p_.ridge_height_m);
      const double slope = sample(rng, p_.ridge_max_slope_deg) * kDeg;
      const double length = sample(rng, p_.ridge_length_m);
      const double yaw = rng.uniform(0.0, M_PI);
      const auto c = place(rng, regions, Region::slopes, p_.edge_margin_m);
      if (!c || height <= 0) continue;
      const double width = kGaussSlope * height / std::tan(slope);
      const double ca = std::cos(yaw), sa = std::sin(yaw);
      const double r = 0.5 * length + 3.0 * width;
      for_box(c->x - r, c->x + r, c->y - r, c->y + r, [&](size_t k, double x, double y) {
        const double dx = x - c->x, dy = y - c->y;
        const double along = ca * dx + sa * dy, across = -sa * dx + ca * dy;
        const double t = std::abs(along) / (0.5 * length);
        if (t >= 1.0 || std::abs(across) > 3.0 * width) return;
        height_[k] += height * std::exp(-across * across / (2 * width * width)) * taper(t, 0.6);
      });
    }
  }

  void add_ditches(const RegionMap& regions) {
    Rng rng(derive_seed(seed_, {hash_name("ditches")}));
    const double step = 4.0;
    for (int i = 0; i < p_.ditch_count; ++i) {
      const double depth = sample(rng, p_.ditch_depth_m);
      const double half_width = 0.5 * sample(rng, p_.ditch_width_m);
      const double length = sample(rng, p_.ditch_length_m);
      const auto c = place(rng, regions, Region::obstacles, p_.edge_margin_m + 0.5 * length);
      if (!c) continue;
      // a gently winding centre line through c: heading random walk of a few degrees per step
      const int steps = std::max(1, static_cast<int>(std::ceil(length / step)));
      double yaw = rng.uniform(0.0, 2.0 * M_PI);
      std::vector<Vec2> line{*c};
      for (int s = 0; s < steps; ++s) {
        yaw += rng.normal(0.0, 6.0 * kDeg);
        line.push_back(line.back() + (length / steps) * Vec2{std::cos(yaw), std::sin(yaw)});
      }
      const Vec2 shift = 0.5 * (line.front() - line.back());
      for (auto& q : line) q = q + shift;
      const double crossing_at = rng.uniform(0.3, 0.7) * length;
      carve_ditch(line, depth, half_width, crossing_at);
    }
  }

  void carve_ditch(const std::vector<Vec2>& line, double depth, double half_width, double crossing_at) {
    double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
    for (const auto& q : line) {
      xmin = std::min(xmin, q.x), xmax = std::max(xmax, q.x);
      ymin = std::min(ymin, q.y), ymax = std::max(ymax, q.y);
    }
    const Polyline poly(line);
    const double length = poly.length();
    const double ramp = 2.0;  // ends and crossing edges slope over this length
    for_box(xmin - half_width, xmax + half_width, ymin - half_width, ymax + half_width, [&](size_t k, double x, double y) {
      const Vec2 p{x, y};
      const double s = poly.project(p);
      const double across = (poly.point_at(s) - p).norm();
      if (across >= half_width) return;
      double along = std::min(1.0, std::min(s, length - s) / ramp);
      if (p_.ditch_crossing_m > 0) {
        const double gap = std::abs(s - crossing_at) - 0.5 * p_.ditch_crossing_m;
        along = std::min(along, std::clamp(gap / ramp, 0.0, 1.0));
      }
      // flat bottom over the middle 40 % of the width, steep rounded walls
      const double d = depth * taper(across / half_width, 0.4) * along;
      carve_[k] = std::max(carve_[k], d);
    });
  }

  // Bilinear carve depth at a point (how deep a ditch is there).
  double carve_at(double x, double y) const {
    const Heightmap& h = hm();
    const double gx = std::clamp((x - h.x0) / h.cell, 0.0, h.nx - 1.0), gy = std::clamp((y - h.y0) / h.cell, 0.0, h.ny - 1.0);
    const int ix = std::min(static_cast<int>(gx), h.nx - 2), iy = std::min(static_cast<int>(gy), h.ny - 2);
    const double fx = gx - ix, fy = gy - iy;
    auto c = [&](int i, int j) { return carve_[static_cast<size_t>(j) * h.nx + i]; };
    return (1 - fy) * ((1 - fx) * c(ix, iy) + fx * c(ix + 1, iy)) + fy * ((1 - fx) * c(ix, iy + 1) + fx * c(ix + 1, iy + 1));
  }

  // Whether an obstacle whose footprint is covered by discs (points, radius) keeps its spacing from
  // the obstacles already placed and stays out of ditches.
  bool clear(const std::vector<Vec2>& points, double radius) const {
    for (const auto& q : points) {
      if (terrain_.obstacle_distance(q.x, q.y) < radius + p_.obstacle_spacing_m) return false;
      const double r = radius + 1.0;
      for (const Vec2 d : {Vec2{0, 0}, Vec2{r, 0}, Vec2{-r, 0}, Vec2{0, r}, Vec2{0, -r}})
        if (carve_at(q.x + d.x, q.y + d.y) > 0.05) return false;
    }
    return true;
  }

  double lowest_ground(const std::vector<Vec2>& points) const {
    double z = 1e300;
    for (const auto& q : points) z = std::min(z, hm().height(q.x, q.y));
    return z;
  }

  static std::vector<Vec2> axis_points(Vec2 c, double yaw, double half_length) {
    std::vector<Vec2> pts;
    const int n = std::max(1, static_cast<int>(std::ceil(half_length)));
    for (int i = -n; i <= n; ++i) {
      const double a = half_length * i / n;
      pts.push_back(c + a * Vec2{std::cos(yaw), std::sin(yaw)});
    }
    return pts;
  }

  void add_boulders(const RegionMap& regions) {
    Rng rng(derive_seed(seed_, {hash_name("boulders")}));
    for (int i = 0; i < p_.boulder_count; ++i) {
      const double radius = sample(rng, p_.boulder_radius_m);
      const double burial = sample(rng, p_.boulder_burial);
      for (int attempt = 0; attempt < 20; ++attempt) {
        const auto c = place(rng, regions, Region::obstacles, p_.edge_margin_m);
        if (!c) break;
        if (!clear({*c}, radius)) continue;
        std::vector<Vec2> rim{*c};
        for (int k = 0; k < 8; ++k) rim.push_back(*c + radius * Vec2{std::cos(k * M_PI / 4), std::sin(k * M_PI / 4)});
        Obstacle o;
        o.shape = Obstacle::Shape::sphere;
        o.kind = "boulder";
        o.x = c->x, o.y = c->y;
        o.z = lowest_ground(rim) + radius * (1.0 - 2.0 * burial);
        o.yaw = 0;
        o.size[0] = radius;
        terrain_.obstacles.push_back(o);
        break;
      }
    }
  }

  void add_logs(const RegionMap& regions) {
    Rng rng(derive_seed(seed_, {hash_name("logs")}));
    for (int i = 0; i < p_.log_count; ++i) {
      const double radius = sample(rng, p_.log_radius_m);
      const double half_length = 0.5 * sample(rng, p_.log_length_m);
      const double yaw = rng.uniform(0.0, M_PI);
      for (int attempt = 0; attempt < 20; ++attempt) {
        const auto c = place(rng, regions, Region::obstacles, p_.edge_margin_m + half_length);
        if (!c) break;
        const auto pts = axis_points(*c, yaw, half_length);
        if (!clear(pts, radius)) continue;
        Obstacle o;
        o.shape = Obstacle::Shape::cylinder;
        o.kind = "log";
        o.x = c->x, o.y = c->y, o.yaw = yaw;
        // sunk by a fifth of its radius so it rests on uneven ground instead of bridging it
        o.z = lowest_ground(pts) + 0.8 * radius;
        o.size[0] = radius;
        o.size[1] = half_length;
        terrain_.obstacles.push_back(o);
        break;
      }
    }
  }

  void add_thin_boxes(const RegionMap& regions, const std::string& kind, int count, const Range& length_m,
                      double height, double thickness) {
    Rng rng(derive_seed(seed_, {hash_name(kind.c_str())}));
    for (int i = 0; i < count; ++i) {
      const double half_length = 0.5 * sample(rng, length_m);
      const double yaw = rng.uniform(0.0, M_PI);
      for (int attempt = 0; attempt < 20; ++attempt) {
        const auto c = place(rng, regions, Region::obstacles, p_.edge_margin_m + half_length);
        if (!c) break;
        const auto pts = axis_points(*c, yaw, half_length);
        if (!clear(pts, 0.5 * thickness)) continue;
        // founded 0.2 m below the lowest ground along it, so no gap opens under it on a slope
        const double base = lowest_ground(pts) - 0.2;
        const double top = std::max(base, hm().height(c->x, c->y)) + height;
        Obstacle o;
        o.shape = Obstacle::Shape::box;
        o.kind = kind;
        o.x = c->x, o.y = c->y, o.yaw = yaw;
        o.size[0] = half_length;
        o.size[1] = 0.5 * thickness;
        o.size[2] = 0.5 * (top - base);
        o.z = base + o.size[2];
        terrain_.obstacles.push_back(o);
        break;
      }
    }
  }

  const TerrainPreset& p_;
  uint64_t seed_;
  Terrain terrain_;
  std::vector<double> height_;  // accumulated in double, stored as float at the end
  std::vector<double> carve_;   // ditch depth below the uncarved ground
};

}  // namespace

std::vector<std::string> terrain_preset_names() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(data_path("terrains"), ec))
    if (entry.path().extension() == ".json") names.push_back(entry.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

Terrain generate_terrain(const TerrainSpec& spec) {
  const TerrainPreset preset = load_terrain_preset(spec);
  return Builder(preset, spec.seed).build();
}

}  // namespace offroad
