// What the renderer tests so that a ray meets few primitives: per camera, each pixel's unit ray
// in the mount frame, tiles of 16 x 16 pixels and super-tiles of 4 x 4 tiles with the cones that
// bound their rays and the ground their rays hit; per frame, the primitives posed for a state
// and, per tile, those that can appear in it (camera rays) or shadow its ground (shadow rays).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

#include "optikin/camera/camera.h"
#include "optikin/sim/renderer.h"
#include "scene.h"

namespace optikin::sim {

constexpr int kTile = 16;
constexpr int kSuper = 4;               // tiles per super-tile side
constexpr double kGroundTexel = 0.002;  // [m] the fine regolith texture's texel

struct CameraRays {
  int w = 0, h = 0;
  // Unit rays in the mount frame, per pixel, in float (half the memory traffic per frame; 1e-7
  // rad is 1e-5 px).
  std::vector<Eigen::Vector3f> rays;
  std::vector<std::array<int, 2>> row_span;  // per row, the valid pixels' [first, last + 1)
  std::vector<std::uint8_t> valid;           // inside the lens' image circle
  Vec3d origin = Vec3d::Zero();              // camera centre in the mount frame
  std::vector<std::uint8_t> ground_level;    // mip level of the fine ground texture per pixel
  int tiles_x = 0, tiles_y = 0;
  std::vector<Vec3d> tile_dir;    // cone axis per tile
  std::vector<double> tile_cos;   // cos of the cone half-angle
  std::vector<double> tile_half;  // cone half-angle
  std::vector<double> tile_sin;
  std::vector<Eigen::Vector4d> tile_ground;  // ground hit bbox per tile (xmin, ymin, xmax, ymax)
  // Super-tiles of kSuper x kSuper tiles, with cones and ground boxes that bound their tiles':
  // the per-frame culling tests a super-tile first, and its tiles only if that passes.
  int supers_x = 0, supers_y = 0;
  std::vector<Vec3d> super_dir;
  std::vector<double> super_half, super_cos, super_sin;
  std::vector<Eigen::Vector4d> super_ground;

  // For a camera on the rover's mount; `ground_max_level`: the fine ground texture's top mip.
  CameraRays(const kinematics::RoverModel& rover, const camera::Camera& camera,
             const RenderOptions& opt, int ground_max_level)
      : w(camera.width()), h(camera.height()) {
    BuildRays(rover, camera, opt.lens_fov_deg);
    BuildGroundLevels(opt.ground_z, ground_max_level);
    BuildTiles(opt.ground_z);
  }

  Vec3d Ray(std::size_t i) const { return rays[i].cast<double>(); }

  template <typename F>
  void ForSuperTiles(int sx, int sy, F&& f) const {
    for (int ty = sy * kSuper; ty < std::min(tiles_y, (sy + 1) * kSuper); ++ty)
      for (int tx = sx * kSuper; tx < std::min(tiles_x, (sx + 1) * kSuper); ++tx)
        f(std::size_t(ty) * tiles_x + tx);
  }

  template <typename F>
  void ForTilePixels(int tx, int ty, F&& f) const {
    for (int v = ty * kTile; v < std::min(h, (ty + 1) * kTile); ++v)
      for (int u = tx * kTile; u < std::min(w, (tx + 1) * kTile); ++u) f(u, v);
  }

 private:
  void BuildRays(const kinematics::RoverModel& rover, const camera::Camera& camera,
                 double lens_fov_deg);
  // Per pixel, the mip level whose texels match the pixel's footprint on the ground.
  void BuildGroundLevels(double ground_z, int max_level);
  void BuildTiles(double ground_z);
};

// One frame's primitives and culling lists.
struct Frame {
  std::vector<Placed> placed;
  std::vector<std::vector<int>> tile_prims;   // camera-ray candidates per tile
  std::vector<std::vector<int>> tile_shadow;  // shadow casters per tile's ground footprint
  std::vector<std::vector<int>> prim_shadow;  // shadow casters per primitive
  GroundPose ground;
  double cos_heading = 1, sin_heading = 0;
  std::vector<Vec3d> centre_from_origin;  // bounding sphere centre - camera centre
};

// The primitives posed for a state (no culling lists).
void PlacePrims(const Scene& scene, const kinematics::RoverModel& rover, const Vec3d& origin,
                const double* state, Frame* f);

// Posed for a state and a ground pose, with the culling lists: per tile, the primitives whose
// cull spheres its cone meets and those that may shadow its ground; per primitive, those that
// may shadow it.
void Place(const Scene& scene, const kinematics::RoverModel& rover, const CameraRays& cam,
           const RenderOptions& opt, const double* state, const GroundPose& ground, Frame* f);

// Whether the camera at `origin` sees `p_in_mount`: nothing of the rover between them (a point
// on a surface is seen when that surface is the first hit, to 0.1 mm). `f` from PlacePrims.
bool Visible(const Scene& scene, const Vec3d& origin, const Frame& f, const Vec3d& p_in_mount);

}  // namespace optikin::sim
