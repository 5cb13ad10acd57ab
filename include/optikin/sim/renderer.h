// Renders the rover through the camera model by per-pixel ray casting: axle beams and linkages
// (boxes), textured wheel cylinders with their white correction markers, AprilTag 36h11 tags from
// the family's real bit patterns, colour markers, and a textured regolith ground plane that moves
// as the rover drives. Lit by a sun with cast shadows (self-shadowing hides markers), with edge
// supersampling, sensor noise, exposure changes and optional motion blur. Deterministic for a
// given seed. No OpenCV: images are plain RGB buffers; files are written at the io edge.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "optikin/camera/camera.h"
#include "optikin/core/image.h"
#include "optikin/kinematics/rover_model.h"

namespace optikin::sim {

using optikin::Image;

// The realism switches. The defaults are what `optikin synth` renders unless told otherwise.
struct RenderOptions {
  int supersampling = 3;     // samples per axis on pixels at an edge (1: none)
  double noise_sigma = 1.5;  // sensor noise, standard deviation [8-bit digital numbers]
  bool shadows = true;       // sun casts shadows (ground and self-shadowing)
  Vec3d sun_in_mount = Vec3d(0.45, 0.30, 0.84).normalized();  // unit vector towards the sun
  double sun_intensity = 0.85;                                // diffuse light from the sun
  double ambient = 0.25;      // sky light, reaching shadowed surfaces too
  double lens_fov_deg = 190;  // the lens' image circle: pixels beyond it stay black
  double ground_z = -0.36;    // ground plane height in the mount frame [m]
  std::uint64_t seed = 1;     // textures and noise derive from it
};

// Where the rover is on the ground: the ground texture is seen through this transform (the
// rover's position x, y [m] and heading [rad] in the world).
struct GroundPose {
  double x = 0, y = 0, heading = 0;
};

// Per-frame lighting: exposure gain (1 = nominal).
struct FrameLighting {
  double exposure = 1.0;
};

class Renderer {
 public:
  Renderer(const kinematics::RoverModel& rover, const camera::Camera& camera,
           const RenderOptions& options);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // One frame at one instant. `state` has rover.num_states() values; `frame_index` seeds the
  // sensor noise.
  Image Render(const double* state, const GroundPose& ground, const FrameLighting& light,
               std::uint64_t frame_index) const;
  // The same into an existing image, reusing its buffer (no allocation in a render loop). A
  // Renderer renders one frame at a time: use one per thread.
  void Render(const double* state, const GroundPose& ground, const FrameLighting& light,
              std::uint64_t frame_index, Image* out) const;
  // Motion blur: the average of sub-frames over the exposure, one state and ground pose each.
  Image RenderBlurred(const std::vector<std::vector<double>>& states,
                      const std::vector<GroundPose>& grounds, const FrameLighting& light,
                      std::uint64_t frame_index) const;

  // For each point (mount frame): whether the camera sees it at this state, i.e. no part of the
  // rover lies between them (points on a surface count as seen when that surface is the first
  // hit). Not whether it is inside the image: project for that.
  std::vector<bool> Visible(const double* state, const std::vector<Vec3d>& points_in_mount) const;

  const RenderOptions& options() const { return options_; }

 private:
  struct Impl;
  RenderOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace optikin::sim
