// A world optikin was not tuned on, drawn from a seed (`optikin synth --randomise SEED`): a
// double-Ackermann rover of other proportions with its own marker layout (tags on the axles,
// the steering linkages or only the knuckles; on white plates or bare; one AprilTag family of
// libapriltag's nine; colour marker pairs or none), its own wheels (radius, width, grousers,
// tread scale, correction marker size, a stripe across the whole tread included), its own camera
// (lens coefficients, field of view, resolution, principal point off centre, response curve), light
// (sun height and direction, fill), ground and sensor noise, wheel start angles anywhere in a turn,
// speed and frame rate. The rover and camera are written as a user would write their files; nothing
// is told to the estimator but what those files say. docs/synthetic-world.md lists the ranges.
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include "optikin/camera/camera.h"
#include "optikin/kinematics/rover_model.h"
#include "optikin/sim/renderer.h"

namespace optikin::sim {

struct RandomWorld {
  kinematics::RoverModel rover;  // named "random_<seed>", its state as the default rover's
  camera::Camera camera;         // response specified (the camera file says it)
  RenderOptions render;          // light, lens image circle, ground height, noise, seed
  double fps = 15;               // 5-20 frames/s
  double mean_speed = 0.2;       // [m/s]
  std::map<std::string, double> wheel_start;  // [rad] per wheel state, anywhere in a turn
  std::string layout;  // one line: which markers where (for logs and the benchmark's table)
};

// Deterministic for a seed (any value; 0 too). `base` supplies what is not drawn: the render
// options' defaults (supersampling, shadows).
RandomWorld MakeRandomWorld(std::uint64_t seed, const RenderOptions& base = {});

}  // namespace optikin::sim
