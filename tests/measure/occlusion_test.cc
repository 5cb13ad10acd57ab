// What stands between the camera and a point (src/measure/occlusion.h): a box, a cylinder, a
// sphere or a tag plate on the line of sight hides what is behind it and nothing in front of or
// beside it; a point's own link's shapes do not hide it (it sits on their surface), plates do;
// and the rover's occluders are its tag plates and shapes.
#include "measure/occlusion.h"

#include <gtest/gtest.h>

#include "measure/rendered.h"

namespace optikin::measure {
namespace {

// An occluder centred at `centre` in the camera frame, its axes the camera's.
Occluder At(const Vec3d& centre, const Vec3d& half, int link, bool plate,
            Occluder::Shape shape = Occluder::Shape::kBox) {
  Occluder o;
  o.from_cam.R = Mat3d::Identity();
  o.from_cam.t = -centre;
  o.half = half;
  o.link = link;
  o.shape = plate ? Occluder::Shape::kPlate : shape;
  return o;
}

TEST(Occlusion, ABoxHidesWhatIsBehindItOnly) {
  const std::vector<Occluder> box = {At(Vec3d(0, 0, 1), Vec3d(0.1, 0.1, 0.1), 3, false)};
  EXPECT_TRUE(Occluded(box, Vec3d(0, 0, 2), -1));
  EXPECT_TRUE(Occluded(box, Vec3d(0.15, 0.1, 2), -1));  // through the box's corner region
  EXPECT_FALSE(Occluded(box, Vec3d(0, 0, 0.5), -1));    // in front of it
  EXPECT_FALSE(Occluded(box, Vec3d(0.5, 0, 2), -1));    // beside it (x = 0.25 at the box)
  EXPECT_FALSE(Occluded(box, Vec3d(0, 0, 2), 3));       // its own link's point
  // Rays along the box's faces: parallel to an axis, inside and outside its slab.
  EXPECT_TRUE(
      Occluded({At(Vec3d(0, 0.05, 1), Vec3d(0.1, 0.1, 0.1), 0, false)}, Vec3d(0, 0, 2), -1));
  EXPECT_FALSE(
      Occluded({At(Vec3d(0.2, 0, 1), Vec3d(0.1, 0.1, 0.1), 0, false)}, Vec3d(0, 0, 2), -1));
}

TEST(Occlusion, APlateHidesWhatIsBehindItWhateverTheLink) {
  const std::vector<Occluder> plate = {At(Vec3d(0, 0, 1), Vec3d(0.05, 0.05, 0), 2, true)};
  EXPECT_TRUE(Occluded(plate, Vec3d(0, 0, 2), -1));
  EXPECT_TRUE(Occluded(plate, Vec3d(0, 0, 2), 2));
  EXPECT_FALSE(Occluded(plate, Vec3d(0, 0, 1), -1));     // on the plate itself
  EXPECT_FALSE(Occluded(plate, Vec3d(0.2, 0, 2), -1));   // x = 0.1 at the plate
  EXPECT_FALSE(Occluded(plate, Vec3d(0, 0, 0.99), -1));  // in front of it
  EXPECT_FALSE(Occluded(plate, Vec3d(1, 0, 0), -1));     // a ray in the plate's plane
}

TEST(Occlusion, ACylinderOrASphereHidesWhatIsBehindItOnly) {
  // A cylinder about the camera's z axis at depth 1 (radius 0.1, 0.2 long), and one lying
  // across the line of sight (its axis the camera's x).
  const Occluder along =
      At(Vec3d(0, 0, 1), Vec3d(0.1, 0.1, 0), 3, false, Occluder::Shape::kCylinder);
  EXPECT_TRUE(Occluded({along}, Vec3d(0, 0, 2), -1));
  EXPECT_FALSE(Occluded({along}, Vec3d(0, 0, 0.85), -1));  // in front of its cap
  EXPECT_FALSE(Occluded({along}, Vec3d(0.25, 0, 2), -1));  // beside it (x = 0.11 to 0.14)
  EXPECT_FALSE(Occluded({along}, Vec3d(0, 0, 2), 3));      // its own link's point
  Occluder across = At(Vec3d(0, 0, 1), Vec3d(0.05, 0.3, 0), 0, false, Occluder::Shape::kCylinder);
  across.from_cam.R = kinematics::RotationAboutAxis(Vec3d::UnitY(), kPi / 2);
  across.from_cam.t = across.from_cam.R * Vec3d(0, 0, -1);
  EXPECT_TRUE(Occluded({across}, Vec3d(0.2, 0, 2), -1));   // x = 0.1 at it: within its length
  EXPECT_FALSE(Occluded({across}, Vec3d(0.7, 0, 2), -1));  // x = 0.35 at it: past its end
  EXPECT_FALSE(Occluded({across}, Vec3d(0, 0.2, 2), -1));  // y = 0.1 at it: beyond its radius
  const Occluder ball = At(Vec3d(0, 0, 1), Vec3d(0.1, 0, 0), 1, false, Occluder::Shape::kSphere);
  EXPECT_TRUE(Occluded({ball}, Vec3d(0.1, 0, 2), -1));    // x = 0.05 at its centre
  EXPECT_FALSE(Occluded({ball}, Vec3d(0.3, 0, 2), -1));   // x = 0.15 at its centre
  EXPECT_FALSE(Occluded({ball}, Vec3d(0, 0, 0.85), -1));  // in front of it
}

TEST(Occlusion, TheRoversOccludersAreItsTagPlatesAndBoxes) {
  const io::RoverSetup& s = testing_rendered::Rig();
  std::vector<kinematics::Rigid3d> poses;
  const std::vector<double> zero(std::size_t(s.rover.num_states()), 0.0);
  kinematics::ForwardKinematics(s.rover, zero.data(), &poses);
  std::size_t tags = 0, boxes = 0;
  for (const auto& l : s.rover.links) {
    tags += l.tags.size();
    boxes += l.boxes.size();
  }
  const std::vector<Occluder> oc = Occluders(s.rover, poses);
  ASSERT_EQ(oc.size(), tags + boxes);
  std::size_t plates = 0;
  for (const Occluder& o : oc) plates += o.shape == Occluder::Shape::kPlate;
  EXPECT_EQ(plates, tags);
  // Each tag's plate holds its centre (the occluder frame's origin) in front of the camera.
  for (const Occluder& o : oc) {
    if (o.shape == Occluder::Shape::kPlate) {
      EXPECT_GT(o.from_cam.Inverse().t.norm(), 0.1);
    }
  }
}

}  // namespace
}  // namespace optikin::measure
