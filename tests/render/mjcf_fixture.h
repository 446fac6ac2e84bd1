// Small MJCF models compiled from strings, for the render tests.
#pragma once

#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>

#include <mujoco/mujoco.h>

namespace offroad::test {

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

/// Compiles `xml` through MuJoCo 2.2.2's virtual file system; throws with MuJoCo's message.
inline ModelPtr load_model(const std::string& xml) {
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* name = "model.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(xml.size())) != 0)
    throw std::runtime_error("cannot make VFS file");
  const int index = mj_findFileVFS(vfs.get(), name);
  std::memcpy(vfs->filedata[index], xml.data(), xml.size());
  char error[1000] = "";
  mjModel* model = mj_loadXML(name, vfs.get(), error, sizeof error);
  mj_deleteVFS(vfs.get());
  if (!model) throw std::runtime_error(std::string("MJCF did not compile: ") + error);
  return ModelPtr(model);
}

inline DataPtr make_data(const mjModel* model) {
  DataPtr data(mj_makeData(model));
  mj_forward(model, data.get());
  return data;
}

/// A camera "onboard" at the origin looking along +x (image right = world -y, image up = world +z),
/// a mocap wall whose front face is at x = 7.5 m, a red marker box ahead, left of and above the
/// optical axis, and geoms in groups 2 and 3 right in front of the camera that observations must
/// not see. `extra` is inserted into the worldbody.
inline std::string camera_scene(const std::string& extra = "") {
  return R"(
<mujoco>
  <visual><global offwidth="640" offheight="360"/></visual>
  <worldbody>
    <light directional="true" pos="0 0 10" dir="0.3 0.2 -1"/>
    <camera name="onboard" pos="0 0 0" xyaxes="0 -1 0 0 0 1" fovy="60"/>
    <body name="wall" mocap="true" pos="7.6 0 0">
      <geom type="box" size="0.1 20 20" rgba="0.6 0.6 0.6 1" group="0"/>
    </body>
    <geom name="marker" type="box" pos="5 1.4 1.4" size="0.3 0.3 0.3" rgba="1 0 0 1" group="0"/>
    <geom name="own_vehicle" type="sphere" pos="1 0 0" size="0.3" rgba="0 0 1 1" group="2"/>
    <geom name="collision_only" type="sphere" pos="2 0 0" size="0.3" rgba="0 1 0 1" group="3"/>
)" + extra + R"(
  </worldbody>
</mujoco>)";
}

/// A flat ground plane and a small box "chassis" (group 2) driving on it, for the video views.
inline std::string vehicle_scene() {
  return R"(
<mujoco>
  <visual><global offwidth="640" offheight="360"/></visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="64" height="64" rgb1="0.45 0.4 0.3" rgb2="0.35 0.32 0.25"/>
    <material name="ground" texture="grid" texrepeat="40 40"/>
  </asset>
  <worldbody>
    <light directional="true" pos="0 0 30" dir="0.4 0.3 -1" castshadow="true"/>
    <geom name="ground" type="plane" size="100 100 0.1" material="ground" group="0"/>
    <geom name="rock" type="sphere" pos="8 3 0.5" size="1" rgba="0.5 0.5 0.5 1" group="0"/>
    <body name="chassis" mocap="true" pos="0 0 0.6">
      <geom type="box" size="2 1 0.5" rgba="0.1 0.3 0.9 1" group="2"/>
      <camera name="onboard" pos="2.1 0 0.6" xyaxes="0 -1 0 0.2 0 1" fovy="70"/>
    </body>
  </worldbody>
</mujoco>)";
}

}  // namespace offroad::test
