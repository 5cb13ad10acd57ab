// The URDF import (io/urdf_import.h): the default rover written as a URDF and a markers file
// gives calib/rover.yaml's forward kinematics to 1e-12 and the same markers; a linear mimic
// follows its source; bad input is refused naming the file and what is wrong.
#include "optikin/io/urdf_import.h"

#include <gtest/gtest.h>

#include <random>
#include <string>

#include "io/expect_input_error.h"
#include "optikin/core/error.h"
#include "optikin/io/rover_io.h"

namespace optikin::io {
namespace {

using test_util::ExpectInputError;

const std::string kDir = std::string(OPTIKIN_SOURCE_DIR) + "/data/urdf/";

void ExpectSameKinematics(const kinematics::RoverModel& a, const kinematics::RoverModel& b) {
  ASSERT_EQ(a.state_names, b.state_names);
  EXPECT_LT((a.cam_from_mount.R - b.cam_from_mount.R).norm(), 1e-12);
  EXPECT_LT((a.cam_from_mount.t - b.cam_from_mount.t).norm(), 1e-12);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<double> q(std::size_t(a.num_states()));
    for (double& x : q) x = u(rng);
    std::vector<kinematics::Rigid3d> pa, pb;
    kinematics::ForwardKinematics(a, q.data(), &pa);
    kinematics::ForwardKinematics(b, q.data(), &pb);
    for (std::size_t l = 0; l < a.links.size(); ++l) {
      const int k = b.LinkIndex(a.links[l].name);
      ASSERT_GE(k, 0) << a.links[l].name;
      EXPECT_LT((pa[l].R - pb[std::size_t(k)].R).norm(), 1e-12) << a.links[l].name;
      EXPECT_LT((pa[l].t - pb[std::size_t(k)].t).norm(), 1e-12) << a.links[l].name;
    }
  }
}

TEST(UrdfImport, TheDefaultRoversUrdfIsTheDefaultRover) {
  const UrdfImport im =
      ImportUrdf(kDir + "default_rover.urdf", kDir + "default_rover_markers.yaml");
  const kinematics::RoverModel rover =
      ReadRover(std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml");
  EXPECT_EQ(im.rover.name, "poster_rover");
  EXPECT_EQ(im.rover.links.size(), rover.links.size() + 1);  // and the camera's link
  ExpectSameKinematics(rover, im.rover);
  // The markers and boxes where the rover file has them.
  for (const kinematics::Link& l : rover.links) {
    const kinematics::Link& m = im.rover.links[std::size_t(im.rover.LinkIndex(l.name))];
    EXPECT_EQ(m.tags.size(), l.tags.size()) << l.name;
    EXPECT_EQ(m.colour_markers.size(), l.colour_markers.size()) << l.name;
    EXPECT_EQ(m.wheel.has_value(), l.wheel.has_value()) << l.name;
    EXPECT_EQ(m.correction_markers.size(), l.correction_markers.size()) << l.name;
    ASSERT_EQ(m.boxes.size(), l.boxes.size()) << l.name;
    for (std::size_t i = 0; i < l.boxes.size(); ++i) {
      EXPECT_LT((m.boxes[i].size - l.boxes[i].size).norm(), 1e-12) << l.name;
      EXPECT_LT((m.boxes[i].link_from_box.t - l.boxes[i].link_from_box.t).norm(), 1e-12);
      EXPECT_NEAR(m.boxes[i].rgb[0], l.boxes[i].rgb[0], 1e-6) << l.name;
    }
  }
  // The wheels' cylinders are the markers file's, not drawn from the URDF: said so.
  int cylinders = 0;
  for (const std::string& w : im.warnings) cylinders += w.find("cylinder") != std::string::npos;
  EXPECT_EQ(cylinders, 4);
  // Written and read back as a rover file: the same again.
  const std::string text = WriteRoverToString(im.rover, "fisheye_190.yaml");
  ExpectSameKinematics(rover, ReadRoverFromString(text, "imported.yaml"));
}

TEST(UrdfImport, TheRockerBogiesUrdfIsTheRockerBogie) {
  const UrdfImport im = ImportUrdf(kDir + "rocker_bogie.urdf", kDir + "rocker_bogie_markers.yaml");
  const kinematics::RoverModel rover =
      ReadRover(std::string(OPTIKIN_SOURCE_DIR) + "/calib/rocker_bogie.yaml");
  EXPECT_EQ(im.rover.name, "rocker_bogie");
  ExpectSameKinematics(rover, im.rover);
  // The differential came through as a linear mimic, the tilted plates with their rotation.
  const kinematics::Joint& right =
      im.rover.joints[std::size_t(im.rover.JointIndex("rocker_right"))];
  ASSERT_TRUE(right.mimic.has_value());
  EXPECT_EQ(right.mimic->source, "rocker_left");
  EXPECT_EQ(right.mimic->multiplier, -1);
  for (const kinematics::Link& l : rover.links) {
    const kinematics::Link& m = im.rover.links[std::size_t(im.rover.LinkIndex(l.name))];
    EXPECT_EQ(m.tags.size(), l.tags.size()) << l.name;
    ASSERT_EQ(m.boxes.size(), l.boxes.size()) << l.name;
    for (std::size_t i = 0; i < l.boxes.size(); ++i)
      EXPECT_LT((m.boxes[i].link_from_box.R - l.boxes[i].link_from_box.R).norm(), 1e-9) << l.name;
  }
}

const char* kRocker = R"(<robot name="rocker">
  <link name="body"/>
  <link name="cam"/>
  <link name="rocker_left"/>
  <link name="rocker_right"/>
  <joint name="cam_fixed" type="fixed"><parent link="body"/><child link="cam"/>
    <origin xyz="0 0 0.5" rpy="3.141592653589793 0 0"/></joint>
  <joint name="rocker_l" type="revolute"><parent link="body"/><child link="rocker_left"/>
    <origin xyz="-0.3 0 0"/><axis xyz="1 0 0"/><limit lower="-0.5" upper="0.5" effort="1" velocity="1"/></joint>
  <joint name="rocker_r" type="revolute"><parent link="body"/><child link="rocker_right"/>
    <origin xyz="0.3 0 0"/><axis xyz="1 0 0"/><limit lower="-0.5" upper="0.5" effort="1" velocity="1"/>
    <mimic joint="rocker_l" multiplier="-1" offset="0.01"/></joint>
</robot>)";

TEST(UrdfImport, CylindersAndSpheresAreDrawnAndAWheelsCylinderIsTheWheel) {
  const char* urdf = R"(<robot name="shapes">
  <link name="body">
    <visual><origin xyz="0 0.1 -0.2" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.02" length="0.3"/></geometry>
      <material name="m"><color rgba="0.2 0.3 0.4 1"/></material></visual>
    <visual><origin xyz="0.1 0 -0.1"/><geometry><sphere radius="0.05"/></geometry></visual>
  </link>
  <link name="cam"/>
  <link name="wheel"><visual><geometry><cylinder radius="0.1" length="0.05"/></geometry></visual></link>
  <joint name="cam_fixed" type="fixed"><parent link="body"/><child link="cam"/>
    <origin rpy="3.141592653589793 0 0"/></joint>
  <joint name="spin" type="continuous"><parent link="body"/><child link="wheel"/>
    <origin xyz="0.3 0 -0.3"/><axis xyz="-1 0 0"/></joint>
</robot>)";
  const UrdfImport im = ImportUrdfFromStrings(
      urdf, "shapes.urdf",
      "camera: cam.yaml\ncamera_link: cam\nlinks:\n  wheel: {wheel: {radius: 0.1, width: 0.05}}\n",
      "markers.yaml");
  const kinematics::Link& body = im.rover.links[std::size_t(im.rover.LinkIndex("mount"))];
  ASSERT_EQ(body.cylinders.size(), 1u);
  EXPECT_EQ(body.cylinders[0].radius, 0.02);
  EXPECT_EQ(body.cylinders[0].length, 0.3);
  EXPECT_NEAR(body.cylinders[0].rgb[1], 0.3, 1e-9);
  // URDF's cylinder is about its z: turned by the visual's roll onto the link's y.
  EXPECT_LT((body.cylinders[0].link_from_cylinder.R.col(2) - Vec3d(0, -1, 0)).norm(), 1e-12);
  ASSERT_EQ(body.spheres.size(), 1u);
  EXPECT_LT((body.spheres[0].p_in_link - Vec3d(0.1, 0, -0.1)).norm(), 1e-12);
  const kinematics::Link& wheel = im.rover.links[std::size_t(im.rover.LinkIndex("wheel"))];
  EXPECT_TRUE(wheel.cylinders.empty()) << "the wheel is drawn as the wheel, once";
  ASSERT_TRUE(wheel.wheel.has_value());
  // Written and read back: the same shapes.
  const kinematics::RoverModel back =
      ReadRoverFromString(WriteRoverToString(im.rover, "cam.yaml"), "shapes.yaml");
  const kinematics::Link& b = back.links[std::size_t(back.LinkIndex("mount"))];
  ASSERT_EQ(b.cylinders.size(), 1u);
  ASSERT_EQ(b.spheres.size(), 1u);
  EXPECT_LT((b.cylinders[0].link_from_cylinder.R - body.cylinders[0].link_from_cylinder.R).norm(),
            1e-12);
  EXPECT_EQ(b.spheres[0].radius, 0.05);
}

TEST(UrdfImport, AMimicFollowsItsSourceLinearly) {
  const UrdfImport im = ImportUrdfFromStrings(
      kRocker, "rocker.urdf", "camera: cam.yaml\ncamera_link: cam\n", "markers.yaml");
  const kinematics::RoverModel& r = im.rover;
  ASSERT_EQ(r.state_names, std::vector<std::string>{"rocker_l"});
  EXPECT_EQ(r.links[0].name, "mount");
  const double q = 0.2;
  EXPECT_NEAR(kinematics::JointValue(r, r.JointIndex("rocker_r"), &q), -0.2 + 0.01, 1e-15);
  EXPECT_LT((r.cam_from_mount.t - Vec3d(0, 0, 0.5)).norm(), 1e-12);  // R = Rx(pi): -(-0.5)
  // Through a rover file and back, the mimic kept.
  const kinematics::RoverModel back =
      ReadRoverFromString(WriteRoverToString(r, "cam.yaml"), "back.yaml");
  EXPECT_NEAR(kinematics::JointValue(back, back.JointIndex("rocker_r"), &q), -0.19, 1e-15);
}

TEST(UrdfImport, BadInputNamesTheFileAndWhat) {
  const std::string markers = "camera: cam.yaml\ncamera_link: cam\n";
  ExpectInputError(
      [&] { ImportUrdfFromStrings("<robot name='x'><link", "bad.urdf", markers, "m.yaml"); },
      {"bad.urdf", "not a URDF"});
  ExpectInputError(
      [&] {
        ImportUrdfFromStrings(kRocker, "r.urdf", "camera: c.yaml\ncamera_link: lens\n", "m.yaml");
      },
      {"m.yaml", "camera_link", "no link 'lens' in r.urdf"});
  ExpectInputError(
      [&] {
        ImportUrdfFromStrings(kRocker, "r.urdf", "camera: c.yaml\ncamera_link: rocker_left\n",
                              "m.yaml");
      },
      {"m.yaml", "moves with joint 'rocker_l'"});
  ExpectInputError(
      [&] {
        ImportUrdfFromStrings(kRocker, "r.urdf", markers + "links:\n  bogie: {tags: []}\n",
                              "m.yaml");
      },
      {"m.yaml", "links.bogie", "no link 'bogie'"});
  ExpectInputError(
      [&] {
        ImportUrdfFromStrings(kRocker, "r.urdf",
                              markers +
                                  "links:\n  rocker_left:\n    tags: [{id: 5, size: 0.05}]\n"
                                  "  rocker_right:\n    tags: [{id: 5, size: 0.05}]\n",
                              "m.yaml");
      },
      {"m.yaml", "tag 5", "used twice"});
  ExpectInputError(
      [&] { ImportUrdfFromStrings(kRocker, "r.urdf", markers + "state: [rocker_r]\n", "m.yaml"); },
      {"m.yaml", "names a mimic joint"});
  ExpectInputError(
      [&] { ImportUrdfFromStrings(kRocker, "r.urdf", markers + "colour: red\n", "m.yaml"); },
      {"m.yaml", "unknown key `colour`"});
  std::string floating = kRocker;
  floating.replace(floating.find("type=\"revolute\""), 15, "type=\"floating\"");
  ExpectInputError([&] { ImportUrdfFromStrings(floating, "f.urdf", markers, "m.yaml"); },
                   {"f.urdf", "rocker_l", "floating or planar"});
}

}  // namespace
}  // namespace optikin::io
