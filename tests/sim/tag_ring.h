// A test scene shared by the renderer and measurement tests: AprilTags at chosen angles off
// the camera axis, each on a white plate, facing the camera.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "optikin/kinematics/rover_model.h"
#include "optikin/kinematics/tag_family.h"

namespace optikin::testing_scenes {

// A mount-only rover holding tags of `family` at given angles off the camera axis, facing the
// camera, each printed 75 mm wide (a tag36h11 of size 60 mm) on a 90 mm plate.
inline kinematics::RoverModel TagRing(const std::vector<double>& angles_deg,
                                      const std::string& family = "tag36h11") {
  const kinematics::TagFamilyLayout* layout = kinematics::FindTagFamily(family);
  if (!layout) throw std::logic_error("TagRing: unknown family " + family);
  kinematics::RoverModel m;
  m.name = "tag_ring";
  m.cam_from_mount.R = kinematics::RotationAboutAxis(Vec3d::UnitX(), kPi);
  kinematics::Link mount;
  mount.name = "mount";
  for (std::size_t i = 0; i < angles_deg.size(); ++i) {
    const double a = DegToRad(angles_deg[i]);
    const double az = DegToRad(40.0 * double(i));
    // Direction in the camera frame, then in the mount frame (camera looks down -z).
    const Vec3d d_cam(std::sin(a) * std::cos(az), std::sin(a) * std::sin(az), std::cos(a));
    const Vec3d d = m.cam_from_mount.R.transpose() * d_cam;
    kinematics::AprilTagMarker t;
    t.family = family;
    t.id = int(i);
    t.size = kinematics::TagSizeForPrinted(*layout, 0.075);
    t.link_from_tag.t = 0.45 * d;
    const Vec3d z = -d;  // face the camera
    const Vec3d x = z.cross(Vec3d::UnitZ()).norm() > 1e-6
                        ? Vec3d(Vec3d::UnitZ().cross(z).normalized())
                        : Vec3d::UnitX();
    t.link_from_tag.R << x, z.cross(x), z;
    mount.tags.push_back(t);
    kinematics::Box plate;  // white plate behind the tag
    plate.link_from_box = t.link_from_tag;
    plate.link_from_box.t -= 0.004 * z;
    plate.size = Vec3d(0.09, 0.09, 0.006);
    plate.rgb = {0.9, 0.9, 0.9};
    mount.boxes.push_back(plate);
  }
  m.links.push_back(mount);
  const std::string problem = m.Finalize();
  if (!problem.empty()) throw std::logic_error("TagRing: " + problem);
  return m;
}

}  // namespace optikin::testing_scenes
