// Writes a synthetic log (docs/log-format.md): the rover rendered along a trajectory, the
// reference sensors a real rover would have, and the truth. The *true* model that renders may
// differ from the nominal one recorded with the log (perturbations, or a given true rover).
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "optikin/camera/response.h"
#include "optikin/io/rover_io.h"
#include "optikin/sim/random_world.h"
#include "optikin/sim/renderer.h"
#include "optikin/sim/trajectory.h"

namespace optikin::sim {

// How the true rover differs from the nominal one.
struct Perturbation {
  Vec3d cam_rotation_deg = Vec3d::Zero();    // extra rotation of cam_from_mount about x, y, z
  Vec3d cam_translation_mm = Vec3d::Zero();  // extra translation of cam_from_mount
  // Zero offsets, alternating in sign along the state (sim::DriveRoles): +, -, +, ... on the
  // steering joints (front_steer +, rear_steer -) and on the revolute suspension joints
  // (front_axle_roll +, rear_axle_roll -; a rocker-bogie's rocker, then its bogies).
  double steer_offset_deg = 0;
  double roll_offset_deg = 0;
  bool any() const {
    return cam_rotation_deg.squaredNorm() > 0 || cam_translation_mm.squaredNorm() > 0 ||
           steer_offset_deg != 0 || roll_offset_deg != 0;
  }
};
// The `calibration` preset's default: 1 deg about each axis, 5 mm, 2 deg steering, 1 deg roll.
Perturbation CalibrationPerturbation();
// The nominal rover with a perturbation applied (zero offsets and cam_from_mount).
kinematics::RoverModel Perturb(const kinematics::RoverModel& nominal, const Perturbation& p);
// The rover with every tag in `family` (kinematics/tag_family.h), printed as wide as before and
// with the same id. Throws UsageError for an unknown family or an id the family lacks.
kinematics::RoverModel WithTagFamily(const kinematics::RoverModel& rover,
                                     const std::string& family);

struct SynthOptions {
  std::string preset = "short";
  std::uint64_t seed = 1;
  double fps = 15;
  std::optional<double> duration_s;  // overrides the preset's
  std::optional<int> width, height;  // render at another size (the camera is scaled)
  bool jpeg = false;                 // JPEG (quality 95) instead of PNG
  RenderOptions render;
  double lighting_variation = 0.08;          // relative exposure drift over the log (smooth)
  int motion_blur_samples = 1;               // sub-frames per frame (1: off)
  double exposure_time_s = 0.01;             // the exposure the sub-frames span
  double frame_drop_probability = 0;         // frames rendered but not written
  std::optional<Perturbation> perturbation;  // default: the preset's (calibration: perturbed)
  std::string true_rover_file;               // render with this rover instead (its camera too)
  // The camera's response: rendered with, and written to the log's camera files (default: the
  // camera file's own, gamma 2.2 when it says none).
  std::optional<camera::Response> response;
  // Print every tag of the rover (nominal and true) in this libapriltag family instead, as wide
  // as it was printed: its size becomes the new family's border square (WithTagFamily).
  std::string tag_family;
  // A world drawn from this seed instead of the rover file (sim/random_world.h): its rover,
  // camera, light, noise, speed, wheel start angles and frame rate; the preset's drive. The
  // perturbation, response, size and duration options still apply.
  std::optional<std::uint64_t> randomise;
  bool world_fps = true;  // with randomise: the world's frame rate (false: `fps`)
  int threads = 2;
};

struct SynthResult {
  int frames_written = 0;
  int frames_dropped = 0;
  double seconds = 0;
};

// `nominal_rover_file` is the rover (and, through it, the camera) a user would pass in; it is
// recorded with the log. progress(done, total) is called after each frame.
SynthResult Synthesize(const std::string& nominal_rover_file, const SynthOptions& options,
                       const std::string& out_dir,
                       const std::function<void(int, int)>& progress = nullptr);

// A camera of another image size: pinhole part scaled about the pixel-centre convention.
// Throws UnsupportedError for models without a focal length (Scaramuzza).
camera::Camera ScaleCamera(const camera::Camera& camera, int width, int height);

}  // namespace optikin::sim
