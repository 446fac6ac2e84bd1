// What a controller sees and what it does.
//
// A controller declares an ObservationSpec; the harness computes only what it asks for (a camera
// frame costs a render, a height patch a resample, the route a projection).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "offroad/geometry.h"

namespace offroad {

/// The command sent to the vehicle at each control step.
struct Action {
  double steer = 0.0;     ///< [-1, 1]: full left (+) to full right (-), Ackermann-mapped to the wheels
  double throttle = 0.0;  ///< [-1, 1]: drive forward (+); negative brakes, and held at rest reverses
};

/// Proprioception and pose. Always provided.
struct VehicleState {
  Pose2 pose;                         ///< planar pose of the chassis, world frame
  double z = 0.0;                     ///< chassis height, world frame
  double roll = 0.0, pitch = 0.0;     ///< radians (pitch positive nose-down, roll positive left side up)
  double speed = 0.0;                 ///< forward velocity in the body frame, m/s (negative reversing)
  double lateral_speed = 0.0;         ///< leftward velocity in the body frame, m/s
  double vertical_speed = 0.0;        ///< upward velocity in the world frame, m/s
  double yaw_rate = 0.0;              ///< rad/s
  std::array<double, 4> wheel_speed{};  ///< rad/s: front-left, front-right, rear-left, rear-right
  double steer_angle = 0.0;           ///< mean front wheel steering angle, radians
  double time = 0.0;                  ///< seconds since the episode started
};

/// A square grid of terrain heights around the vehicle, in the body-yaw frame.
struct HeightPatch {
  int size = 0;              ///< samples per side
  double resolution = 0.0;   ///< metres between samples
  /// Heights relative to the chassis height, row-major: sample (i, j) is at body-frame
  /// x = (i - (size-1)/2) * resolution forward, y = (j - (size-1)/2) * resolution left;
  /// obstacles count as tall terrain.
  std::vector<float> heights;
};

/// An image: `channels` values per pixel, row-major from the top-left.
struct Image {
  int width = 0;
  int height = 0;
  int channels = 0;
  std::vector<float> data;   ///< depth: metres along the optical axis; rgb: [0, 1]
};

/// What a controller asks the harness to compute each step.
struct ObservationSpec {
  bool route = false;              ///< the reference path ahead, in the body frame
  int route_points = 10;
  double route_spacing = 3.0;      ///< metres between route points
  bool height_patch = false;       ///< privileged: exact terrain heights around the vehicle
  int height_patch_size = 33;
  double height_patch_resolution = 0.5;
  bool depth = false;              ///< onboard camera depth image
  bool rgb = false;                ///< onboard camera colour image
  int camera_width = 64;
  int camera_height = 64;
};

/// One step's observation. Fields not requested in the spec are left empty.
struct Observation {
  VehicleState state;
  Action previous_action;
  std::vector<Vec2> route_ahead;   ///< body frame, starting at the projection of the vehicle
  HeightPatch height_patch;
  Image depth;
  Image rgb;
};

}  // namespace offroad
