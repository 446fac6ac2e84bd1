#include "render/renderer.h"

#include <GL/osmesa.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "offroad/error.h"

namespace offroad {
namespace {

// The thread's OSMesa context. MuJoCo draws into its own framebuffer objects (mjFB_OFFSCREEN), so
// the buffer OSMesa needs to make the context current is never drawn into and can be tiny.
class ThreadGlContext {
 public:
  ThreadGlContext() {
    // 24-bit depth and 8-bit stencil for the default framebuffer; MuJoCo's FBOs carry their own.
    context_ = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
    if (!context_) throw std::runtime_error("OSMesa: cannot create an off-screen OpenGL context");
    buffer_.assign(4 * kSide * kSide, 0);
  }
  ~ThreadGlContext() {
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

 private:
  static constexpr int kSide = 16;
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

// One mjrContext: the GL objects of a model at a fixed offscreen size and quality.
struct GlModelContext {
  mjrContext context;
  int width = 0, height = 0;
  bool made = false;

  GlModelContext() { mjr_defaultContext(&context); }

  // (Re)creates the context when it does not yet cover width x height. `model_copy` is a shallow
  // copy of the model with the quality fields this context wants.
  void ensure(const mjModel& model_copy, int w, int h) {
    if (made && w <= width && h <= height) return;
    free();
    mjModel sized = model_copy;
    sized.vis.global.offwidth = width = std::max(w, width);
    sized.vis.global.offheight = height = std::max(h, height);
    std::lock_guard<std::mutex> lock(make_context_mutex());
    mjr_makeContext(&sized, &context, mjFONTSCALE_50);
    made = true;
    if (context.offWidth < width || context.offHeight < height)
      throw std::runtime_error("MuJoCo: the offscreen buffer could not be allocated at " +
                               std::to_string(width) + "x" + std::to_string(height));
  }
  void free() {
    if (made) mjr_freeContext(&context);
    made = false;
  }
};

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
  const mjtNum radius[3] = {markers.waypoint_radius, markers.waypoint_radius, markers.waypoint_radius};
  for (const auto& p : markers.waypoints) {
    mjvGeom* g = next();
    if (!g) return;
    const mjtNum pos[3] = {p.x, p.y, p.z};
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
  mjModel observation_model;  // shallow copies carrying the per-context quality settings
  mjModel video_model;
  GlModelContext observation_context;
  GlModelContext video_context;
  int chassis_body = -1;
  // chase-camera smoothing state
  bool chase_valid = false;
  double chase_time = 0, chase_azimuth = 0;
  std::vector<float> depth_buffer;
  std::vector<unsigned char> rgb_buffer;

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
    observation_context.ensure(observation_model, width, height);
    mjr_setBuffer(mjFB_OFFSCREEN, &observation_context.context);
    mjr_render(mjrRect{0, 0, width, height}, &scene, &observation_context.context);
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
    r.observation_option.geomgroup[g] = g == 0;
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

  thread_gl();
}

Renderer::~Renderer() {
  if (!impl_) return;
  Impl& r = *impl_;
  // GL objects belong to the creating thread's context; on another thread they cannot be freed.
  if (std::this_thread::get_id() == r.owner) {
    try {
      thread_gl();
      r.observation_context.free();
      r.video_context.free();
    } catch (const std::exception&) {
    }
  }
  mjv_freeScene(&r.scene);
}

void Renderer::refresh_heightfield(int hfield_id) {
  Impl& r = *impl_;
  r.check_thread();
  if (hfield_id < 0 || hfield_id >= r.model->nhfield)
    throw InputError("heightfield id " + std::to_string(hfield_id) + " is not in the model (it has " +
                     std::to_string(r.model->nhfield) + ")");
  thread_gl();
  for (GlModelContext* c : {&r.observation_context, &r.video_context})
    if (c->made) mjr_uploadHField(r.model, &c->context, hfield_id);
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
                 &r.observation_context.context);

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
                 &r.observation_context.context);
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
  mjv_updateScene(r.model, const_cast<mjData*>(data), &r.video_option, nullptr, &view, mjCAT_ALL,
                  &r.scene);
  for (int k = 0; k < mjNRNDFLAG; ++k) r.scene.flags[k] = r.video_flags[k];
  cull_to_frustum(r.scene, static_cast<double>(width) / height, kShadowMargin);
  if (markers) add_markers(r.scene, *markers);

  r.video_context.ensure(r.video_model, width, height);
  r.video_context.context.shadowClip = static_cast<float>(kVideoShadowRadius);
  r.centre_shadows(view);
  mjr_setBuffer(mjFB_OFFSCREEN, &r.video_context.context);
  const mjrRect viewport{0, 0, width, height};
  mjr_render(viewport, &r.scene, &r.video_context.context);
  cv::Mat image(height, width, CV_8UC3);
  mjr_readPixels(image.data, nullptr, viewport, &r.video_context.context);
  cv::flip(image, image, 0);
  cv::cvtColor(image, image, cv::COLOR_RGB2BGR);
  return image;
}

}  // namespace offroad
