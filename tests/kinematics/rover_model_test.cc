// The rover model: the default file, forward kinematics against hand-computed poses, Ackermann
// geometry, autodiff through the kinematics, and malformed rover files.
#include "optikin/kinematics/rover_model.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "optikin/core/error.h"
#include "optikin/io/rover_io.h"

namespace optikin::kinematics {
namespace {

const std::string kRoverFile = std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml";

class DefaultRover : public ::testing::Test {
 protected:
  const RoverModel rover_ = io::ReadRover(kRoverFile);
  std::vector<double> State(std::initializer_list<std::pair<const char*, double>> values) const {
    std::vector<double> q(rover_.num_states(), 0.0);
    for (const auto& [name, v] : values) {
      const int s = rover_.StateIndex(name);
      EXPECT_GE(s, 0) << name;
      q[s] = v;
    }
    return q;
  }
  Rigid3d Pose(const std::vector<double>& q, const char* link) const {
    std::vector<Rigid3d> poses;
    ForwardKinematics(rover_, q.data(), &poses);
    const int l = rover_.LinkIndex(link);
    EXPECT_GE(l, 0) << link;
    return poses[l];
  }
};

TEST_F(DefaultRover, HasThePosterJointsInStateOrder) {
  EXPECT_EQ(rover_.state_names,
            (std::vector<std::string>{"front_axle_roll", "front_axle_height", "rear_axle_roll",
                                      "rear_axle_height", "front_steer", "rear_steer", "wheel_fl",
                                      "wheel_fr", "wheel_rl", "wheel_rr"}));
  EXPECT_EQ(rover_.links[rover_.LinkIndex("front_axle")].tags.size(), 2u);
  EXPECT_TRUE(rover_.links[rover_.LinkIndex("wheel_rr")].wheel.has_value());
  // The camera looks down: its z axis is the mount's -z.
  EXPECT_NEAR((rover_.cam_from_mount.R.transpose() * Vec3d::UnitZ() - Vec3d(0, 0, -1)).norm(), 0,
              1e-12);
  const io::RoverSetup setup = io::ReadRoverSetup(kRoverFile);
  EXPECT_EQ(setup.camera.model_name(), "kannala_brandt");
}

TEST_F(DefaultRover, ZeroStatePosesAreTheFileOrigins) {
  const auto q = State({});
  EXPECT_NEAR((Pose(q, "front_axle").t - Vec3d(0, 0.30, -0.25)).norm(), 0, 1e-15);
  EXPECT_NEAR((Pose(q, "wheel_fl").t - Vec3d(-0.30, 0.30, -0.25)).norm(), 0, 1e-15);
  EXPECT_NEAR((Pose(q, "wheel_rr").t - Vec3d(0.30, -0.30, -0.25)).norm(), 0, 1e-15);
  EXPECT_NEAR((Pose(q, "wheel_rr").R - Mat3d::Identity()).norm(), 0, 1e-15);
}

TEST_F(DefaultRover, AxleHeightAndRollByHand) {
  const double roll = 0.1, h = 0.02;
  const auto q = State({{"front_axle_roll", roll}, {"front_axle_height", h}});
  EXPECT_NEAR((Pose(q, "front_axle").t - Vec3d(0, 0.30, -0.25 + h)).norm(), 0, 1e-15);
  // Roll about +y: the left end (x < 0) goes up for a positive roll.
  const Vec3d expected(-0.30 * std::cos(roll), 0.30, -0.25 + h + 0.30 * std::sin(roll));
  EXPECT_NEAR((Pose(q, "wheel_fl").t - expected).norm(), 0, 1e-15);
  EXPECT_NEAR((Pose(q, "rear_axle").t - Vec3d(0, -0.30, -0.25)).norm(), 0, 1e-15);
}

TEST_F(DefaultRover, PositiveWheelAngleRollsForward) {
  const double a = 0.5;
  const Rigid3d w = Pose(State({{"wheel_fl", a}}), "wheel_fl");
  const Vec3d top_in_mount = w * Vec3d(0, 0, 0.11);
  // The top of the wheel moves forward (+y) and the front moves down.
  EXPECT_NEAR(top_in_mount[1] - 0.30, 0.11 * std::sin(a), 1e-15);
  EXPECT_LT((w * Vec3d(0, 0.11, 0))[2], -0.25);
}

TEST_F(DefaultRover, DoubleAckermannWheelsShareOneTurningCentre) {
  // Front and rear steering opposite: the instantaneous centre lies on the mount's x axis.
  for (double delta : {-0.5, -0.2, 0.05, 0.3, 0.52}) {
    const auto q = State({{"front_steer", delta}, {"rear_steer", -delta}});
    const Vec3d icr(-0.30 / std::tan(delta), 0, -0.25);
    for (const char* wheel : {"wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"}) {
      const Rigid3d w = Pose(q, wheel);
      const Vec3d rolling = w.R.col(1);  // wheel frame y: the direction it rolls
      const Vec3d to_icr = (icr - w.t).normalized();
      EXPECT_NEAR(rolling.dot(to_icr), 0, 1e-12) << wheel << " at steer " << delta;
    }
    // The steering linkage itself turns by delta about the axle's z.
    const Rigid3d link = Pose(q, "front_steer_link");
    EXPECT_NEAR(std::atan2(link.R(1, 0), link.R(0, 0)), delta, 1e-12);
  }
}

TEST_F(DefaultRover, ZeroOffsetsShiftThePhysicalJoint) {
  RoverModel shifted = rover_;
  shifted.joints[shifted.JointIndex("front_axle_roll")].zero_offset = 0.02;
  const auto q = State({{"front_axle_roll", 0.08}});
  std::vector<Rigid3d> a, b;
  ForwardKinematics(shifted, q.data(), &a);
  const auto q2 = State({{"front_axle_roll", 0.10}});
  ForwardKinematics(rover_, q2.data(), &b);
  const int l = rover_.LinkIndex("wheel_fl");
  EXPECT_NEAR((a[l].t - b[l].t).norm(), 0, 1e-15);
}

TEST_F(DefaultRover, JetDerivativesMatchFiniteDifferences) {
  using Jet = ceres::Jet<double, 10>;
  std::vector<double> q = State({{"front_axle_roll", 0.07},
                                 {"front_axle_height", -0.01},
                                 {"rear_axle_roll", -0.05},
                                 {"front_steer", 0.25},
                                 {"rear_steer", -0.2},
                                 {"wheel_fl", 1.3},
                                 {"wheel_rr", -0.4}});
  std::vector<Jet> qj;
  for (int i = 0; i < 10; ++i) qj.emplace_back(q[i], i);
  std::vector<Rigid3<Jet>> pj;
  ForwardKinematics(rover_, qj.data(), &pj);
  const Vec3d p_in_wheel(0.03, 0.08, 0.05);
  for (const char* link : {"wheel_fl", "wheel_fr", "front_steer_link", "rear_axle"}) {
    const int l = rover_.LinkIndex(link);
    const Vec3<Jet> pm = pj[l] * p_in_wheel.cast<Jet>();
    for (int s = 0; s < 10; ++s) {
      auto qp = q, qm = q;
      qp[s] += 1e-6;
      qm[s] -= 1e-6;
      std::vector<Rigid3d> a, b;
      ForwardKinematics(rover_, qp.data(), &a);
      ForwardKinematics(rover_, qm.data(), &b);
      const Vec3d fd = (a[l] * p_in_wheel - b[l] * p_in_wheel) / 2e-6;
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(pm[k].v[s], fd[k], 1e-8) << link << " state " << s;
    }
  }
}

TEST_F(DefaultRover, WrittenFileReadsBackTheSameModel) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("optikin_rover_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "rover.yaml").string();
  io::WriteRover(rover_, path, std::string(OPTIKIN_SOURCE_DIR) + "/calib/fisheye_190.yaml");
  const RoverModel back = io::ReadRover(path);
  EXPECT_EQ(back.state_names, rover_.state_names);
  ASSERT_EQ(back.links.size(), rover_.links.size());
  ASSERT_EQ(back.joints.size(), rover_.joints.size());
  EXPECT_NEAR((back.cam_from_mount.R - rover_.cam_from_mount.R).norm(), 0, 1e-12);
  const auto q = State({{"front_axle_roll", 0.1}, {"front_steer", 0.3}, {"wheel_fr", 2.0}});
  std::vector<Rigid3d> a, b;
  ForwardKinematics(rover_, q.data(), &a);
  ForwardKinematics(back, q.data(), &b);
  for (std::size_t l = 0; l < a.size(); ++l) {
    EXPECT_NEAR((a[l].t - b[l].t).norm(), 0, 1e-12) << rover_.links[l].name;
    EXPECT_NEAR((a[l].R - b[l].R).norm(), 0, 1e-12) << rover_.links[l].name;
  }
  EXPECT_EQ(back.links[rover_.LinkIndex("front_axle")].tags[1].id, 1);
  std::filesystem::remove_all(dir);
}

// --- malformed rover files -----------------------------------------------------------------

std::string DefaultText() {
  std::ifstream in(kRoverFile);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

void ExpectError(const std::string& text, std::initializer_list<const char*> says) {
  try {
    io::ReadRoverFromString(text, "rover.yaml");
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("rover.yaml", 0), 0u) << m;
    for (const char* s : says) EXPECT_NE(m.find(s), std::string::npos) << m;
  }
}

TEST(RoverFile, MalformedFilesNameTheProblem) {
  const std::string t = DefaultText();
  ExpectError(Replace(t, "colour_markers:   # pair A", "colour_marker:   # pair A"),
              {"links[2].colour_marker", "unknown key `colour_marker`"});
  ExpectError(Replace(t, "parent: mount, child: front_axle_slide",
                      "parent: chassis, child: front_axle_slide"),
              {"joint `front_axle_height`", "unknown parent link `chassis`"});
  ExpectError(Replace(t, "type: prismatic, parent: mount, child: front_axle_slide",
                      "type: sliding, parent: mount, child: front_axle_slide"),
              {"joints[0].type", "unknown joint type 'sliding'"});
  ExpectError(Replace(t, "front_steer, rear_steer, wheel_fl", "front_steer, wheel_fl"),
              {"joint `rear_steer` is movable but not in the state list"});
  ExpectError(Replace(t, "ackermann: {source: front_steer, icr_y: -0.30, wheel_x: -0.30}",
                      "ackermann: {source: steering, icr_y: -0.30, wheel_x: -0.30}"),
              {"wheel_fl_steer", "unknown Ackermann source joint `steering`"});
  ExpectError(Replace(t, "ackermann: {source: front_steer, icr_y: -0.30, wheel_x: -0.30}",
                      "ackermann: {source: front_steer, icr_y: -0.30, wheel_x: -0.30},\n"
                      "     mimic: {source: front_steer, multiplier: 0.9}"),
              {"wheel_fl_steer", "an Ackermann or a linear mimic, not both"});
  ExpectError(Replace(t, "ackermann: {source: front_steer, icr_y: -0.30, wheel_x: -0.30}}",
                      "mimic: {source: wheel_fr_steer}}"),
              {"wheel_fl_steer", "mimic source must not itself be a mimic"});
  ExpectError(Replace(t, "ackermann: {source: front_steer, icr_y: -0.30, wheel_x: -0.30}}",
                      "mimic: {source: rear_steer}}"),
              {"wheel_fl_steer", "mimic source must come before it"});
  ExpectError(Replace(t, "ackermann: {source: front_steer, icr_y: -0.30, wheel_x: -0.30}}",
                      "mimic: {source: front_steer, multiplier: 0}}"),
              {"wheel_fl_steer", "multiplier must be a non-zero number"});
  ExpectError(Replace(t, "ackermann: {source: front_steer, icr_y: -0.30, wheel_x: -0.30}}",
                      "mimic: {source: front_steer, gain: 2}}"),
              {"joints[3].mimic.gain", "unknown key"});
  ExpectError(Replace(t, "{id: 0, size: 0.06,", "{family: tag37h11, id: 0, size: 0.06,"),
              {"tags[0].family", "unknown tag family 'tag37h11'", "tagStandard41h12"});
  ExpectError(Replace(t, "{id: 0, size: 0.06,", "{family: tag25h9, id: 35, size: 0.06,"),
              {"tags[0].id", "35"});
  ExpectError(Replace(t, "{id: 3, size: 0.06,", "{id: 0, size: 0.06,"),
              {"tag 0", "used twice", "front_axle"});
  ExpectError(Replace(t, "{id: 3, size: 0.06,", "{family: tagStandard41h12, id: 0, size: 0.06,"),
              {"tag 0", "used twice", "whatever their family"});
  ExpectError(Replace(t, "{id: 0, size: 0.06,", "{id: 0, size: -0.06,"),
              {"tags[0].size", "positive"});
  ExpectError(Replace(t, "axis: [0, 1, 0], limits: [-0.35, 0.35]}",
                      "axis: [0, 0, 0], limits: [-0.35, 0.35]}"),
              {"joints[1].axis", "non-zero direction"});
  ExpectError(Replace(t, "limits: [-0.06, 0.06]}", "limits: [0.06, -0.06]}"),
              {"limits", "lower limit above"});
  ExpectError(Replace(t, "camera: fisheye_190.yaml\n", ""), {"camera", "missing key"});
  ExpectError(Replace(t, "rotation: [3.141592653589793, 0, 0]", "rotation: [3.14, .nan, 0]"),
              {"cam_from_mount.rotation[1]", "finite number"});
  ExpectError("just text", {"expected a YAML map"});
}

}  // namespace
}  // namespace optikin::kinematics
