// The ground a trajectory drives over: a plane at the rover's wheel contact height with rocks
// (smooth raised-cosine bumps) scattered along the path, in the world frame of GroundPose. It
// moves a rover's suspension joints (a rocker-bogie's rockers and bogies): each wheel is raised
// to rest on it. The renderer still draws the ground as a plane: the rocks are felt, not seen.
#pragma once

#include <cstdint>
#include <vector>

#include "optikin/core/types.h"
#include "optikin/sim/renderer.h"

namespace optikin::sim {

struct Rock {
  double x = 0, y = 0;  // [m] centre in the world
  double radius = 0;    // [m] of its footprint
  double height = 0;    // [m] at its centre
};

class Terrain {
 public:
  Terrain() = default;
  explicit Terrain(std::vector<Rock> rocks);
  // Rocks along a path: on each wheel track (x offsets in the mount frame), one every 0.4-1.2 m
  // of path, 2-7 cm high x `scale`, 12-30 cm across. Deterministic for a seed.
  static Terrain AlongPath(const std::vector<GroundPose>& path, const std::vector<double>& tracks_x,
                           double scale, std::uint64_t seed);

  // Height above the plane [m] at a world point.
  double HeightAt(double x, double y) const;
  // How high above the plane a wheel of `radius` must have its centre to rest on the terrain,
  // rolling in the world direction (dx, dy) (unit) with its centre over (x, y): the highest
  // contact along the wheel's plane (a smooth maximum, within a few mm; exactly `radius` on
  // flat ground).
  double WheelCentreHeight(double x, double y, double dx, double dy, double radius) const;

  const std::vector<Rock>& rocks() const { return rocks_; }

 private:
  std::vector<Rock> rocks_;
};

}  // namespace optikin::sim
