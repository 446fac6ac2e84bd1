#include "render/renderer.h"

#include <GL/osmesa.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <thread>
#include <unordered_map>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "offroad/error.h"

namespace offroad {
namespace {

// The thread's OSMesa context, alive until the thread exits. MuJoCo draws into its own framebuffer
// objects (mjFB_OFFSCREEN), so the buffer OSMesa needs to make the context current is never drawn into
// and can be tiny. Keeping one context per thread matters for speed too: llvmpipe compiles its shader
// variants per context.
class ThreadGlContext;
// The calling thread's GL context if it has one (null before the first render and after thread exit).
thread_local ThreadGlContext* current_thread_gl = nullptr;

class ThreadGlContext {
 public:
  ThreadGlContext() : serial_(next_serial()) {
    // 24-bit depth and 8-bit stencil for the default framebuffer; MuJoCo's FBOs carry their own.
    context_ = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
    if (!context_) throw std::runtime_error("OSMesa: cannot create an off-screen OpenGL context");
    buffer_.assign(4 * kSide * kSide, 0);
    current_thread_gl = this;
  }
  ~ThreadGlContext() {
    current_thread_gl = nullptr;
    if (OSMesaGetCurrentContext() == context_) OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0);
    OSMesaDestroyContext(context_);
  }
  ThreadGlContext(const ThreadGlContext&) = delete;
  ThreadGlContext& operator=(const ThreadGlContext&) = delete;

  void make_current() {
    if (OSMesaGetCurrentContext() == context_) return;
    if (!OSMesaMakeCurrent(context_, buffer_.data(), GL_UNSIGNED_BYTE, kSide, kSide))
      throw std::runtime_error("OSMesa: cannot make the off-screen OpenGL context current");
  }
  /// Unique over the process's lifetime (thread ids are reused, GL contexts must not be confused).
  uint64_t serial() const { return serial_; }

 private:
  static uint64_t next_serial() {
    static std::atomic<uint64_t> counter{0};
    return ++counter;
  }
  static constexpr int kSide = 16;
  uint64_t serial_;
  OSMesaContext context_ = nullptr;
  std::vector<unsigned char> buffer_;
};

ThreadGlContext& thread_gl() {
  thread_local ThreadGlContext context;
  context.make_current();
  return context;
}

// MuJoCo loads its GL function pointers into process-wide globals inside mjr_makeContext; two
// threads doing that at once would race on them.
std::mutex& make_context_mutex() {
  static std::mutex mutex;
  return mutex;
}

// Built-in geoms (boulders as spheres and ellipsoids) are tessellated at mjr_makeContext time; the
// observation context uses a coarser mesh, which a 64 x 64 depth image cannot tell apart.
constexpr int kObservationSlices = 12;
constexpr int kObservationStacks = 8;
// Video quality against speed on llvmpipe (one core, 640 x 360 chase view, see docs/rendering.md):
// any multisampling with shadows halves the frame rate (4x MSAA: 17 frames/s, none: 33), so video
// renders without it; a 1024 shadow map over kVideoShadowRadius (8 cm texels) costs ~7 ms less per
// frame than 2048, and the model default 4096 more than the rest of the frame.
constexpr int kVideoSamples = 0;
constexpr int kVideoShadowSize = 1024;
// MuJoCo fits one directional shadow map over the whole model (radius extent * shadowclip), which on
// a 257 m map leaves ~20 cm per texel. Video frames instead centre the shadow map on what the camera
// looks at, over this radius, and move directional lights to look at that centre.
constexpr double kVideoShadowRadius = 40.0;
constexpr double kShadowLightDistance = 100.0;

// Geoms this far outside the video frustum are still drawn, for the shadows they cast into it.
constexpr double kShadowMargin = 8.0;

// Video camera placement.
constexpr double kChaseDistance = 11.0;       // metres from the chassis
constexpr double kChaseElevation = -17.0;     // degrees (negative looks down)
constexpr double kChaseLookHeight = 1.0;      // metres above the chassis origin
constexpr double kChaseYawTimeConstant = 0.6; // seconds; smooths heading changes
constexpr double kTopViewSpan = 60.0;         // metres of ground across the image height

// One mjrContext: the GL objects of a model at a fixed offscreen size and quality, on the GL context
// of the thread that made it.
struct GlModelContext {
  mjrContext context;
  int width = 0, height = 0;
  bool made = false;
  uint64_t gl_serial = 0;  // ThreadGlContext::serial() of the context the GL objects live in

  GlModelContext() { mjr_defaultContext(&context); }
  ~GlModelContext() { free(); }
  GlModelContext(const GlModelContext&) = delete;
  GlModelContext& operator=(const GlModelContext&) = delete;

  // (Re)creates the context when it does not yet cover width x height. `model_copy` is a shallow
  // copy of the model with the quality fields and heightfields this context wants.
  void ensure(const mjModel& model_copy, int w, int h) {
    if (made && w <= width && h <= height) return;
    free();
    mjModel sized = model_copy;
    sized.vis.global.offwidth = width = std::max(w, width);
    sized.vis.global.offheight = height = std::max(h, height);
    std::lock_guard<std::mutex> lock(make_context_mutex());
    gl_serial = thread_gl().serial();
    mjr_makeContext(&sized, &context, mjFONTSCALE_50);
    made = true;
    if (context.offWidth < width || context.offHeight < height)
      throw std::runtime_error("MuJoCo: the offscreen buffer could not be allocated at " +
                               std::to_string(width) + "x" + std::to_string(height));
  }
  // GL objects can only be freed in the GL context that holds them; from any other thread (or after
  // the owning thread exited, which destroyed them with its context) there is nothing to do.
  void free() {
    if (made && current_thread_gl && current_thread_gl->serial() == gl_serial) {
      current_thread_gl->make_current();
      mjr_freeContext(&context);
    }
    made = false;
  }
};

// The bytes mjr_makeContext reads from a model, hashed: two models with the same fingerprint get
// identical GL objects, so they can share one mjrContext. The offscreen size is left out (contexts
// grow on demand). nullopt for models with skins (uploaded from per-step state; not shared).
std::optional<uint64_t> context_fingerprint(const mjModel& m) {
  if (m.nskin > 0) return std::nullopt;
  uint64_t h = 0x6f66662d726f6164ULL;
  auto mix = [&h](uint64_t v) {
    h ^= v + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
  };
  auto bytes = [&mix](const void* p, size_t n) {
    mix(n);
    if (n > 0) mix(std::hash<std::string_view>{}(std::string_view(static_cast<const char*>(p), n)));
  };
  mjVisual vis = m.vis;
  vis.global.offwidth = vis.global.offheight = 0;
  bytes(&vis, sizeof vis);
  bytes(&m.stat, sizeof m.stat);
  const int counts[] = {m.nmesh, m.nmeshvert, m.nmeshtexvert, m.nmeshface, m.nmeshgraph, m.nhfield, m.ntex};
  bytes(counts, sizeof counts);
  bytes(m.mesh_vertadr, sizeof(int) * m.nmesh);
  bytes(m.mesh_vertnum, sizeof(int) * m.nmesh);
  bytes(m.mesh_texcoordadr, sizeof(int) * m.nmesh);
  bytes(m.mesh_faceadr, sizeof(int) * m.nmesh);
  bytes(m.mesh_facenum, sizeof(int) * m.nmesh);
  bytes(m.mesh_graphadr, sizeof(int) * m.nmesh);
  bytes(m.mesh_vert, sizeof(float) * 3 * m.nmeshvert);
  bytes(m.mesh_normal, sizeof(float) * 3 * m.nmeshvert);
  bytes(m.mesh_texcoord, sizeof(float) * 2 * m.nmeshtexvert);
  bytes(m.mesh_face, sizeof(int) * 3 * m.nmeshface);
  bytes(m.mesh_graph, sizeof(int) * m.nmeshgraph);
  for (int i = 0; i < m.nhfield; ++i) {
    bytes(m.hfield_size + 4 * i, 4 * sizeof(mjtNum));
    const int dims[2] = {m.hfield_nrow[i], m.hfield_ncol[i]};
    bytes(dims, sizeof dims);
    bytes(m.hfield_data + m.hfield_adr[i], sizeof(float) * dims[0] * dims[1]);
  }
  bytes(m.tex_type, sizeof(int) * m.ntex);
  bytes(m.tex_height, sizeof(int) * m.ntex);
  bytes(m.tex_width, sizeof(int) * m.ntex);
  bytes(m.tex_adr, sizeof(int) * m.ntex);
  bytes(m.tex_rgb, m.ntexdata);
  return h;
}

// Most contexts a thread keeps for Renderers that no longer use them (~60 terrains in training, two
// contexts at most per model; a 64 x 64 observation context of a terrain holds a few MB).
constexpr size_t kMaxIdleContexts = 96;

// The thread's mjrContexts by model fingerprint. A Renderer for a model that was rendered before on
// this thread (e.g. a World rebuilt on a terrain it drove before) reuses its GL objects instead of
// uploading the meshes, heightfields and textures again: mjr_makeContext is most of the cost of a
// Renderer on a large terrain.
class ContextCache {
 public:
  std::shared_ptr<GlModelContext> get(uint64_t key) {
    auto [it, inserted] = entries_.try_emplace(key);
    if (inserted) it->second.context = std::make_shared<GlModelContext>();
    it->second.last_use = ++clock_;
    if (inserted) evict();
    return it->second.context;
  }

 private:
  // Drops the least recently used contexts that no Renderer holds, beyond kMaxIdleContexts.
  void evict() {
    size_t idle = 0;
    for (const auto& [key, e] : entries_) idle += e.context.use_count() == 1;
    while (idle > kMaxIdleContexts) {
      auto oldest = entries_.end();
      for (auto it = entries_.begin(); it != entries_.end(); ++it)
        if (it->second.context.use_count() == 1 && (oldest == entries_.end() || it->second.last_use < oldest->second.last_use))
          oldest = it;
      entries_.erase(oldest);
      --idle;
    }
  }
  struct Entry {
    std::shared_ptr<GlModelContext> context;
    uint64_t last_use = 0;
  };
  std::unordered_map<uint64_t, Entry> entries_;
  uint64_t clock_ = 0;
};

ContextCache& thread_contexts() {
  thread_gl();  // constructed first, so the cache (and its GL objects) is destroyed before it
  thread_local ContextCache cache;
  return cache;
}

// Removes scene geoms that lie entirely outside the camera's view frustum; MuJoCo 2.2.2 draws every
// geom in the scene, and a few dozen finely tessellated boulders behind the camera otherwise cost as
// much as the terrain in front of it.
// `margin` (metres) keeps geoms just outside the view that may still cast shadows into it.
void cull_to_frustum(mjvScene& scene, double aspect, double margin) {
  const mjvGLCamera camera = mjv_averageCamera(&scene.camera[0], &scene.camera[1]);
  const float* f = camera.forward;
  const float* u = camera.up;
  const float r[3] = {f[1] * u[2] - f[2] * u[1], f[2] * u[0] - f[0] * u[2], f[0] * u[1] - f[1] * u[0]};
  const double n = camera.frustum_near, far = camera.frustum_far;
  const double top = camera.frustum_top, bottom = camera.frustum_bottom;
  const double half_width = 0.5 * (top - bottom) * aspect;
  const double right_edge = camera.frustum_center + half_width;
  const double left_edge = camera.frustum_center - half_width;
  // outward side-plane normals in camera coordinates (right, up, forward), through the eye
  struct Plane { double x, y, z; };
  auto unit = [](Plane p) {
    const double l = std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
    return Plane{p.x / l, p.y / l, p.z / l};
  };
  const Plane sides[4] = {unit({0, n, -top}), unit({0, -n, bottom}), unit({n, 0, -right_edge}),
                          unit({-n, 0, left_edge})};
  int kept = 0;
  for (int i = 0; i < scene.ngeom; ++i) {
    const mjvGeom& g = scene.geoms[i];
    bool visible = true;
    if (g.modelrbound > 0) {
      const double d[3] = {g.pos[0] - camera.pos[0], g.pos[1] - camera.pos[1], g.pos[2] - camera.pos[2]};
      const double cx = d[0] * r[0] + d[1] * r[1] + d[2] * r[2];
      const double cy = d[0] * u[0] + d[1] * u[1] + d[2] * u[2];
      const double cz = d[0] * f[0] + d[1] * f[1] + d[2] * f[2];
      const double radius = g.modelrbound + margin;
      if (cz + radius < n || cz - radius > far) visible = false;
      for (const Plane& p : sides)
        if (visible && p.x * cx + p.y * cy + p.z * cz > radius) visible = false;
    }
    if (visible) scene.geoms[kept++] = g;
  }
  scene.ngeom = kept;
}

// Marker colours: waypoints amber, the predicted path cyan; a little emission keeps them readable in
// shadow and from far away.
constexpr float kWaypointRgba[4] = {1.0f, 0.72f, 0.1f, 1.0f};
constexpr float kPathRgba[4] = {0.1f, 0.85f, 1.0f, 1.0f};
constexpr float kMarkerEmission = 0.45f;

// Appends the markers to the scene as decoration geoms (after mjv_updateScene, which resets it).
void add_markers(mjvScene& scene, const SceneMarkers& markers) {
  auto next = [&scene]() -> mjvGeom* {
    return scene.ngeom < scene.maxgeom ? &scene.geoms[scene.ngeom++] : nullptr;
  };
  auto decorate = [](mjvGeom* g) {
    g->category = mjCAT_DECOR;
    g->objtype = mjOBJ_UNKNOWN;
    g->objid = -1;
    g->emission = kMarkerEmission;
    g->specular = 0.2f;
  };
  for (const auto& w : markers.waypoints) {
    mjvGeom* g = next();
    if (!g) return;
    const mjtNum radius[3] = {w.radius, w.radius, w.radius};
    const mjtNum pos[3] = {w.centre.x, w.centre.y, w.centre.z};
    mjv_initGeom(g, mjGEOM_SPHERE, radius, pos, nullptr, kWaypointRgba);
    decorate(g);
  }
  for (size_t i = 0; i + 1 < markers.path.size(); ++i) {
    const auto& a = markers.path[i];
    const auto& b = markers.path[i + 1];
    if (std::hypot(b.x - a.x, b.y - a.y, b.z - a.z) < 1e-6) continue;
    mjvGeom* g = next();
    if (!g) return;
    mjv_initGeom(g, mjGEOM_CAPSULE, nullptr, nullptr, nullptr, kPathRgba);
    mjv_makeConnector(g, mjGEOM_CAPSULE, markers.path_width, a.x, a.y, a.z, b.x, b.y, b.z);
    decorate(g);
  }
}

// The top view's light, whatever the model's: seen from straight above, the model's near-overhead
// sun and the camera's headlight light every slope alike, and 1-2 m ditches vanish into the ground's
// texture. One low sun from the north-west (the cartographic hillshade convention: slopes facing the
// top-left of the picture lit, those facing away dark) over an even ambient light shades the relief.
constexpr double kHillshadeAzimuthDeg = 315.0;  // where the light comes from, clockwise from north
constexpr double kHillshadeElevationDeg = 35.0;
constexpr float kHillshadeAmbient = 0.45f;
constexpr float kHillshadeDiffuse = 0.8f;

void light_as_hillshade(mjvScene& scene) {
  const double azimuth = kHillshadeAzimuthDeg * M_PI / 180.0;
  const double elevation = kHillshadeElevationDeg * M_PI / 180.0;
  mjvLight sun{};
  // the direction the light travels: away from the sun
  sun.dir[0] = static_cast<float>(-std::sin(azimuth) * std::cos(elevation));
  sun.dir[1] = static_cast<float>(-std::cos(azimuth) * std::cos(elevation));
  sun.dir[2] = static_cast<float>(-std::sin(elevation));
  sun.attenuation[0] = 1.0f;
  sun.cutoff = 180.0f;
  for (int k = 0; k < 3; ++k) {
    sun.ambient[k] = kHillshadeAmbient;
    sun.diffuse[k] = kHillshadeDiffuse;
    sun.specular[k] = 0.05f;
  }
  sun.directional = 1;
  scene.lights[0] = sun;
  scene.nlight = 1;
}

}  // namespace

std::string render_backend() {
  thread_gl();
  auto text = [](GLenum name) {
    const GLubyte* s = glGetString(name);
    return s ? std::string(reinterpret_cast<const char*>(s)) : std::string("unknown");
  };
  return text(GL_RENDERER) + ", " + text(GL_VERSION);
}

struct Renderer::Impl {
  const mjModel* model = nullptr;
  std::thread::id owner;
  int max_width = 0, max_height = 0;
  mjvScene scene;
  mjvOption observation_option;
  mjvOption video_option;
  mjtByte video_flags[mjNRNDFLAG];
  // Shallow copies of the model for mjr_makeContext, carrying the per-context quality settings, and
  // heightfield sizes in which a heightfield no drawn geom uses (the 257 x 257 collision terrain in
  // group 3) is a 2 x 2 stand-in: uploading it was most of the cost of a context.
  mjModel observation_model;
  mjModel video_model;
  std::vector<int> upload_nrow, upload_ncol;
  // The GL objects: from the thread's cache, or private once a heightfield was refreshed (the
  // model's content then no longer matches the fingerprint others would look it up by).
  struct Slot {
    std::shared_ptr<GlModelContext> context;
    bool shared = false;
    uint64_t key = 0;  // the fingerprint it is cached under, when shared
  };
  Slot observation_slot, video_slot;
  int chassis_body = -1;
  // chase-camera smoothing state
  bool chase_valid = false;
  double chase_time = 0, chase_azimuth = 0;
  std::vector<float> depth_buffer;
  std::vector<unsigned char> rgb_buffer;

  // The context of `slot`, looked up in the thread's cache at first use, covering width x height.
  GlModelContext& context(Slot& slot, const mjModel& upload_model, int width, int height) {
    const GlModelContext* c = slot.context.get();
    if (c && slot.shared && c->made && (width > c->width || height > c->height) &&
        context_fingerprint(upload_model) != slot.key) {
      // growing remakes the GL objects from the model, whose heightfields changed without a
      // refresh: that content must not go into the cache under the old fingerprint
      slot = Slot{std::make_shared<GlModelContext>(), false, 0};
    }
    if (!slot.context) {
      const std::optional<uint64_t> key = context_fingerprint(upload_model);
      slot.shared = key.has_value();
      slot.key = key.value_or(0);
      slot.context = key ? thread_contexts().get(*key) : std::make_shared<GlModelContext>();
    }
    slot.context->ensure(upload_model, width, height);
    return *slot.context;
  }

  void check_thread() const {
    if (std::this_thread::get_id() != owner)
      throw std::logic_error("internal error: a Renderer was used on a thread other than its creator's");
  }

  void check_size(int width, int height) const {
    if (width <= 0 || height <= 0 || width > max_width || height > max_height)
      throw InputError("render size " + std::to_string(width) + "x" + std::to_string(height) +
                       " is outside 1x1 .. " + std::to_string(max_width) + "x" +
                       std::to_string(max_height) + " (the Renderer's maximum)");
  }

  int model_camera(const std::string& name) const {
    return mj_name2id(model, mjOBJ_CAMERA, name.c_str());
  }

  mjvCamera fixed_camera(const std::string& name) const {
    const int id = model_camera(name);
    if (id < 0) throw InputError("camera '" + name + "' is not in the model");
    mjvCamera camera;
    mjv_defaultCamera(&camera);
    camera.type = mjCAMERA_FIXED;
    camera.fixedcamid = id;
    return camera;
  }

  int require_chassis(const std::string& view) const {
    if (chassis_body < 0)
      throw InputError("camera '" + view + "' follows body 'chassis', which is not in the model");
    return chassis_body;
  }

  mjvCamera chase_camera(const mjData* data) {
    const int body = require_chassis("chase");
    const mjtNum* x = data->xmat + 9 * body;
    const double heading = std::atan2(x[3], x[0]) * 180.0 / M_PI;
    const double dt = data->time - chase_time;
    if (!chase_valid || dt < 0 || dt > 2.0) {
      chase_azimuth = heading;
    } else {
      const double alpha = 1.0 - std::exp(-dt / kChaseYawTimeConstant);
      const double error = std::remainder(heading - chase_azimuth, 360.0);
      chase_azimuth = std::remainder(chase_azimuth + alpha * error, 360.0);
    }
    chase_valid = true;
    chase_time = data->time;
    mjvCamera camera;
    mjv_defaultCamera(&camera);
    camera.type = mjCAMERA_FREE;
    for (int k = 0; k < 3; ++k) camera.lookat[k] = data->xpos[3 * body + k];
    camera.lookat[2] += kChaseLookHeight;
    camera.distance = kChaseDistance;
    camera.azimuth = chase_azimuth;
    camera.elevation = kChaseElevation;
    return camera;
  }

  mjvCamera top_camera(const mjData* data) const {
    const int body = require_chassis("top");
    mjvCamera camera;
    mjv_defaultCamera(&camera);
    camera.type = mjCAMERA_FREE;
    for (int k = 0; k < 3; ++k) camera.lookat[k] = data->xpos[3 * body + k];
    const double half_fovy = 0.5 * model->vis.global.fovy * M_PI / 180.0;
    camera.distance = 0.5 * kTopViewSpan / std::tan(half_fovy);
    camera.azimuth = 90.0;  // world +y (north) points up in the image
    camera.elevation = -90.0;
    return camera;
  }

  // Re-aims directional shadow-casting lights at the middle of what `view` shows (see
  // kVideoShadowRadius); called after mjv_updateScene.
  void centre_shadows(const mjvCamera& view) {
    double centre[3];
    const mjvGLCamera eye = mjv_averageCamera(&scene.camera[0], &scene.camera[1]);
    if (view.type == mjCAMERA_FREE) {
      // ahead of the followed point along the view's horizontal direction
      const double h = std::hypot(eye.forward[0], eye.forward[1]);
      const double ahead = h > 0.3 ? 0.4 * kVideoShadowRadius : 0.0;
      for (int k = 0; k < 2; ++k) centre[k] = view.lookat[k] + (h > 0.3 ? ahead * eye.forward[k] / h : 0.0);
      centre[2] = view.lookat[2];
    } else {
      for (int k = 0; k < 3; ++k) centre[k] = eye.pos[k] + 0.5 * kVideoShadowRadius * eye.forward[k];
    }
    for (int i = 0; i < scene.nlight; ++i) {
      mjvLight& light = scene.lights[i];
      if (!light.directional || !light.castshadow) continue;
      const double norm = std::sqrt(light.dir[0] * light.dir[0] + light.dir[1] * light.dir[1] +
                                    light.dir[2] * light.dir[2]);
      if (norm <= 0) continue;
      for (int k = 0; k < 3; ++k)
        light.pos[k] = static_cast<float>(centre[k] - kShadowLightDistance * light.dir[k] / norm);
    }
  }

  // Fills the scene for an observation from a model camera: only group-0 geoms, no effects.
  void update_observation_scene(const mjData* data, const std::string& camera_name, int width,
                                int height, bool lights) {
    mjvCamera camera = fixed_camera(camera_name);
    // mjv_updateScene takes a mutable mjData but only reads the state for these categories.
    mjv_updateScene(model, const_cast<mjData*>(data), &observation_option, nullptr, &camera,
                    mjCAT_ALL, &scene);
    for (int k = 0; k < mjNRNDFLAG; ++k) scene.flags[k] = 0;
    scene.flags[mjRND_CULL_FACE] = 1;
    if (!lights) scene.nlight = 0;
    for (int k = 0; k < scene.nlight; ++k) scene.lights[k].castshadow = 0;
    cull_to_frustum(scene, static_cast<double>(width) / height, 0.0);
    GlModelContext& gl = context(observation_slot, observation_model, width, height);
    mjr_setBuffer(mjFB_OFFSCREEN, &gl.context);
    mjr_render(mjrRect{0, 0, width, height}, &scene, &gl.context);
  }
};

Renderer::Renderer(const mjModel* model, int max_width, int max_height) : impl_(new Impl) {
  if (!model) throw std::logic_error("internal error: Renderer given a null model");
  if (max_width <= 0 || max_height <= 0)
    throw InputError("Renderer maximum size " + std::to_string(max_width) + "x" +
                     std::to_string(max_height) + " must be positive");
  Impl& r = *impl_;
  r.model = model;
  r.owner = std::this_thread::get_id();
  r.max_width = max_width;
  r.max_height = max_height;
  r.chassis_body = mj_name2id(model, mjOBJ_BODY, "chassis");

  mjv_defaultOption(&r.observation_option);
  for (int g = 0; g < mjNGROUP; ++g) {
    r.observation_option.geomgroup[g] = g == kObservationGeomGroup;
    r.observation_option.sitegroup[g] = 0;
    r.observation_option.jointgroup[g] = 0;
    r.observation_option.tendongroup[g] = 0;
    r.observation_option.actuatorgroup[g] = 0;
    r.observation_option.skingroup[g] = 0;
  }
  r.video_option = r.observation_option;
  r.video_option.geomgroup[2] = 1;
  r.video_option.skingroup[2] = 1;

  // Room for every model geom plus MuJoCo's decorations and the video markers.
  mjv_defaultScene(&r.scene);
  mjv_makeScene(model, &r.scene, model->ngeom + 64 + SceneMarkers::kCapacity);
  for (int k = 0; k < mjNRNDFLAG; ++k) r.video_flags[k] = r.scene.flags[k];
  r.video_flags[mjRND_SHADOW] = 1;
  r.video_flags[mjRND_SKYBOX] = 1;
  r.video_flags[mjRND_REFLECTION] = 1;

  // Multisampling cannot be switched off after mjr_makeContext, so observations get their own
  // context built from a shallow copy of the model with offsamples = 0 (no edge blending in depth).
  r.observation_model = *model;
  r.observation_model.vis.quality.offsamples = 0;
  r.observation_model.vis.quality.numslices = std::min(model->vis.quality.numslices, kObservationSlices);
  r.observation_model.vis.quality.numstacks = std::min(model->vis.quality.numstacks, kObservationStacks);
  r.observation_model.vis.quality.shadowsize = 16;
  r.video_model = *model;
  r.video_model.vis.quality.shadowsize = std::min(model->vis.quality.shadowsize, kVideoShadowSize);
  r.video_model.vis.quality.offsamples = kVideoSamples;
  // A geom is drawn when its group is on in either option (MuJoCo clamps the group into range).
  std::vector<char> drawn(model->nhfield, 0);
  for (int g = 0; g < model->ngeom; ++g) {
    if (model->geom_type[g] != mjGEOM_HFIELD || model->geom_dataid[g] < 0) continue;
    const int group = std::clamp(model->geom_group[g], 0, mjNGROUP - 1);
    if (r.observation_option.geomgroup[group] || r.video_option.geomgroup[group]) drawn[model->geom_dataid[g]] = 1;
  }
  r.upload_nrow.assign(model->hfield_nrow, model->hfield_nrow + model->nhfield);
  r.upload_ncol.assign(model->hfield_ncol, model->hfield_ncol + model->nhfield);
  for (int i = 0; i < model->nhfield; ++i) {
    if (drawn[i]) continue;
    r.upload_nrow[i] = std::min(r.upload_nrow[i], 2);  // its own first values: in range of hfield_data
    r.upload_ncol[i] = std::min(r.upload_ncol[i], 2);
  }
  for (mjModel* copy : {&r.observation_model, &r.video_model}) {
    copy->hfield_nrow = r.upload_nrow.data();
    copy->hfield_ncol = r.upload_ncol.data();
  }

  thread_gl();
}

Renderer::~Renderer() {
  if (!impl_) return;
  Impl& r = *impl_;
  // Shared contexts stay in the thread's cache; a private one is freed with its last reference
  // (GlModelContext::free skips GL objects of another thread's context).
  r.observation_slot.context.reset();
  r.video_slot.context.reset();
  mjv_freeScene(&r.scene);
}

void Renderer::refresh_heightfield(int hfield_id) {
  Impl& r = *impl_;
  r.check_thread();
  if (hfield_id < 0 || hfield_id >= r.model->nhfield)
    throw InputError("heightfield id " + std::to_string(hfield_id) + " is not in the model (it has " +
                     std::to_string(r.model->nhfield) + ")");
  thread_gl();
  for (auto [slot, upload_model] : {std::pair{&r.observation_slot, &r.observation_model},
                                    std::pair{&r.video_slot, &r.video_model}}) {
    if (!slot->context) continue;
    if (slot->shared) {
      // Other Renderers may hold the cached context: this one gets its own, made from the changed
      // model at the next render.
      *slot = Impl::Slot{std::make_shared<GlModelContext>(), false, 0};
    } else if (slot->context->made) {
      mjr_uploadHField(upload_model, &slot->context->context, hfield_id);
    }
  }
}

Image Renderer::depth(const mjData* data, int width, int height, const std::string& camera) {
  Impl& r = *impl_;
  r.check_thread();
  r.check_size(width, height);
  thread_gl();
  r.update_observation_scene(data, camera, width, height, /*lights=*/false);
  const size_t n = static_cast<size_t>(width) * height;
  r.depth_buffer.resize(n);
  mjr_readPixels(nullptr, r.depth_buffer.data(), mjrRect{0, 0, width, height},
                 &r.observation_slot.context->context);

  // invert the perspective depth mapping with the planes the scene was rendered with
  const double z_near = r.scene.camera[0].frustum_near;
  const double z_far = r.scene.camera[0].frustum_far;
  const double a = z_near * z_far, b = z_far - z_near;
  Image image;
  image.width = width;
  image.height = height;
  image.channels = 1;
  image.data.resize(n);
  for (int row = 0; row < height; ++row) {
    const float* src = r.depth_buffer.data() + static_cast<size_t>(height - 1 - row) * width;
    float* dst = image.data.data() + static_cast<size_t>(row) * width;
    for (int col = 0; col < width; ++col) dst[col] = static_cast<float>(a / (z_far - src[col] * b));
  }
  return image;
}

Image Renderer::rgb(const mjData* data, int width, int height, const std::string& camera) {
  Impl& r = *impl_;
  r.check_thread();
  r.check_size(width, height);
  thread_gl();
  r.update_observation_scene(data, camera, width, height, /*lights=*/true);
  const size_t n = static_cast<size_t>(width) * height;
  r.rgb_buffer.resize(3 * n);
  mjr_readPixels(r.rgb_buffer.data(), nullptr, mjrRect{0, 0, width, height},
                 &r.observation_slot.context->context);
  Image image;
  image.width = width;
  image.height = height;
  image.channels = 3;
  image.data.resize(3 * n);
  constexpr float kScale = 1.0f / 255.0f;
  for (int row = 0; row < height; ++row) {
    const unsigned char* src = r.rgb_buffer.data() + 3 * static_cast<size_t>(height - 1 - row) * width;
    float* dst = image.data.data() + 3 * static_cast<size_t>(row) * width;
    for (int k = 0; k < 3 * width; ++k) dst[k] = src[k] * kScale;
  }
  return image;
}

cv::Mat Renderer::frame(const mjData* data, int width, int height, const std::string& camera,
                        const SceneMarkers* markers) {
  Impl& r = *impl_;
  r.check_thread();
  r.check_size(width, height);
  thread_gl();

  mjvCamera view;
  if (r.model_camera(camera) >= 0) {
    view = r.fixed_camera(camera);
  } else if (camera == "chase") {
    view = r.chase_camera(data);
  } else if (camera == "top") {
    view = r.top_camera(data);
  } else {
    throw InputError("camera '" + camera +
                     "' is neither in the model nor one of the video views 'chase', 'top'");
  }
  // the student's camera sits above the bonnet: drawn from there, the car's own body would fill the
  // bottom of the picture, which the observations never show
  const mjvOption& option = camera == "onboard" ? r.observation_option : r.video_option;
  mjv_updateScene(r.model, const_cast<mjData*>(data), &option, nullptr, &view, mjCAT_ALL, &r.scene);
  for (int k = 0; k < mjNRNDFLAG; ++k) r.scene.flags[k] = r.video_flags[k];
  if (camera == "top") light_as_hillshade(r.scene);
  cull_to_frustum(r.scene, static_cast<double>(width) / height, kShadowMargin);
  if (markers) add_markers(r.scene, *markers);

  GlModelContext& gl = r.context(r.video_slot, r.video_model, width, height);
  gl.context.shadowClip = static_cast<float>(kVideoShadowRadius);
  r.centre_shadows(view);
  mjr_setBuffer(mjFB_OFFSCREEN, &gl.context);
  const mjrRect viewport{0, 0, width, height};
  mjr_render(viewport, &r.scene, &gl.context);
  cv::Mat image(height, width, CV_8UC3);
  mjr_readPixels(image.data, nullptr, viewport, &gl.context);
  cv::flip(image, image, 0);
  cv::cvtColor(image, image, cv::COLOR_RGB2BGR);
  return image;
}

}  // namespace offroad
