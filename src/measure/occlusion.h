// What of the rover can stand between the camera and a point: every tag's plate (the black
// square and its one-cell white border, as the renderer draws it) and every box, cylinder and
// sphere of the rover file, posed in the camera frame for one frame. The colour markers use it to
// drop a marker that is partly hidden (its visible part's centroid is not its centre).
#pragma once

#include <vector>

#include "optikin/kinematics/rover_model.h"

namespace optikin::measure {

struct Occluder {
  enum class Shape { kBox, kPlate, kCylinder, kSphere };
  kinematics::Rigid3d from_cam;  // occluder frame from camera frame
  // box: half sizes; plate: (half extent, half extent, 0); cylinder (about z): (radius, half
  // length, 0); sphere: (radius, 0, 0)
  Vec3d half;
  int link = -1;
  Shape shape = Shape::kBox;
};

// The rover's occluders at this frame's link poses (mount frame, from forward kinematics).
std::vector<Occluder> Occluders(const kinematics::RoverModel& rover,
                                const std::vector<kinematics::Rigid3d>& poses);

// True when the segment from the camera to p (camera frame) passes through an occluder before
// p. The shapes of `link` (the point's own link) are skipped: the point sits on their surface.
bool Occluded(const std::vector<Occluder>& occluders, const Vec3d& p, int link);

}  // namespace optikin::measure
