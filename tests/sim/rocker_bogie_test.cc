// The six-wheel rocker-bogie (calib/rocker_bogie.yaml) in the synthetic world: what drives each
// joint, its corner wheels steering about one turning centre, its rockers and bogies following
// the rocks under its wheels (and only those), the calibration sweep and the perturbation.
#include <gtest/gtest.h>

#include <cmath>

#include "optikin/io/rover_io.h"
#include "optikin/sim/synth.h"
#include "optikin/sim/trajectory.h"
#include "sim/terrain.h"

namespace optikin::sim {
namespace {

const kinematics::RoverModel& RockerBogie() {
  static const kinematics::RoverModel r =
      io::ReadRover(std::string(OPTIKIN_SOURCE_DIR) + "/calib/rocker_bogie.yaml");
  return r;
}
const kinematics::RoverModel& Default() {
  static const kinematics::RoverModel r =
      io::ReadRover(std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml");
  return r;
}

double MaxAbs(const Trajectory& t, int s) {
  double m = 0;
  for (double x = 0; x <= t.duration_s(); x += 0.05) m = std::max(m, std::abs(t.StateAt(x)[s]));
  return m;
}

TEST(RockerBogie, EachJointHasTheRoleItsPlaceGivesIt) {
  const kinematics::RoverModel& r = RockerBogie();
  const std::vector<DriveRole> roles = DriveRoles(r);
  ASSERT_EQ(roles.size(), 13u);
  for (const char* s : {"rocker_left", "bogie_left", "bogie_right"})
    EXPECT_EQ(roles[std::size_t(r.StateIndex(s))], DriveRole::kSuspension) << s;
  for (const char* s : {"steer_fl", "steer_fr", "steer_rl", "steer_rr"})
    EXPECT_EQ(roles[std::size_t(r.StateIndex(s))], DriveRole::kSteering) << s;
  for (const char* s : {"wheel_fl", "wheel_ml", "wheel_rr"})
    EXPECT_EQ(roles[std::size_t(r.StateIndex(s))], DriveRole::kWheel) << s;
  // The default rover: its named joints.
  const std::vector<DriveRole> d = DriveRoles(Default());
  EXPECT_EQ(d[std::size_t(Default().StateIndex("front_axle_height"))], DriveRole::kSuspension);
  EXPECT_EQ(d[std::size_t(Default().StateIndex("rear_steer"))], DriveRole::kSteering);
  // Both stand on the plane at z = -0.36.
  EXPECT_NEAR(RestGroundZ(r, 0), -0.36, 1e-12);
  EXPECT_NEAR(RestGroundZ(Default(), 0), -0.36, 1e-12);
}

TEST(RockerBogie, TheCornerWheelsTurnAboutOneCentre) {
  const kinematics::RoverModel& r = RockerBogie();
  TrajectoryOptions o = PresetOptions("dataset1", 2);
  o.roughness = 0;  // on rocks the tilted knuckles turn about centres a few per cent apart
  const Trajectory t(r, o);
  std::vector<kinematics::Rigid3d> poses;
  double max_steer = 0;
  for (double s = 0; s <= t.duration_s(); s += 0.5) {
    const std::vector<double> q = t.StateAt(s);
    kinematics::ForwardKinematics(r, q.data(), &poses);
    // Each steered knuckle's normal line meets the mount's x axis (y = 0) at the turning centre.
    std::vector<double> centre;
    for (const char* k : {"knuckle_fl", "knuckle_fr", "knuckle_rl", "knuckle_rr"}) {
      const kinematics::Rigid3d& p = poses[std::size_t(r.LinkIndex(k))];
      const Vec3d heading = p.R.col(1);
      if (std::abs(heading[0]) < 1e-4) continue;  // straight: the centre at infinity
      // p + u * (heading rotated by -90 deg) on y = 0.
      const Vec3d normal(heading[1], -heading[0], 0);
      centre.push_back(p.t[0] - p.t[1] / normal[1] * normal[0]);
      max_steer = std::max(max_steer, std::abs(std::atan2(-heading[0], heading[1])));
    }
    for (double c : centre) EXPECT_NEAR(c, centre[0], 1e-9 * std::max(1.0, c * c)) << s;
  }
  EXPECT_GT(max_steer, DegToRad(10));
}

TEST(RockerBogie, RocksMoveTheRockersAndBogiesAndFlatGroundDoesNot) {
  const kinematics::RoverModel& r = RockerBogie();
  const Trajectory rough(r, PresetOptions("dataset1", 1));
  TrajectoryOptions o = PresetOptions("dataset1", 1);
  o.roughness = 0;
  const Trajectory flat(r, o);
  for (const char* s : {"rocker_left", "bogie_left", "bogie_right"}) {
    const int i = r.StateIndex(s);
    EXPECT_GT(MaxAbs(rough, i), DegToRad(1)) << s;
    EXPECT_LE(MaxAbs(rough, i), r.joints[std::size_t(r.JointIndex(s))].upper + 1e-12) << s;
    EXPECT_LT(MaxAbs(flat, i), 1e-12) << s;
  }
  // The differential: the right rocker mirrors the left.
  std::vector<kinematics::Rigid3d> poses;
  const std::vector<double> q = rough.StateAt(30);
  EXPECT_DOUBLE_EQ(kinematics::JointValue(r, r.JointIndex("rocker_right"), q.data()),
                   -q[std::size_t(r.StateIndex("rocker_left"))]);
}

TEST(RockerBogie, AWheelRestsOnARockByItsHighestContact) {
  const Terrain ground({Rock{0, 0, 0.1, 0.05}});
  EXPECT_NEAR(ground.HeightAt(0, 0), 0.05, 1e-15);
  EXPECT_EQ(ground.HeightAt(0.1, 0), 0);
  EXPECT_NEAR(ground.HeightAt(0.05, 0), 0.025, 1e-15);
  // Over flat ground the centre is one radius up; over the rock's top, the rock's height more.
  // (A smooth maximum: within a few mm of the highest contact, exact on flat ground.)
  EXPECT_NEAR(ground.WheelCentreHeight(1, 1, 0, 1, 0.09), 0.09, 1e-15);
  EXPECT_NEAR(ground.WheelCentreHeight(0, 0, 0, 1, 0.09), 0.14, 0.003);
  // Ahead of the rock, the wheel's front already touches it and it is raised.
  EXPECT_GT(ground.WheelCentreHeight(0, -0.08, 0, 1, 0.09), 0.09 + 1e-3);
  // Rocks along a path lie on its tracks, and a zero scale lays none.
  std::vector<GroundPose> path;
  for (int k = 0; k <= 1000; ++k) path.push_back({0, 0.01 * k, 0});
  const Terrain laid = Terrain::AlongPath(path, {-0.3, 0.3}, 1, 5);
  ASSERT_GE(laid.rocks().size(), 10u);
  for (const Rock& k : laid.rocks()) EXPECT_NEAR(std::abs(k.x), 0.3, 0.1);
  EXPECT_TRUE(Terrain::AlongPath(path, {-0.3, 0.3}, 0, 5).rocks().empty());
}

TEST(RockerBogie, TheSuspensionMovesSmoothly) {
  // A rover's mass on its suspension: no jump of the rockers or bogies from one 5 ms sample to
  // the next, whatever the rocks (a jump of 1.3 deg made every wheel's flow fail at once).
  const kinematics::RoverModel& r = RockerBogie();
  const Trajectory t(r, PresetOptions("dataset1", 1));
  double worst = 0;
  std::vector<double> prev = t.StateAt(0);
  for (double s = 0.005; s <= t.duration_s(); s += 0.005) {
    const std::vector<double> q = t.StateAt(s);
    for (const char* name : {"rocker_left", "bogie_left", "bogie_right"}) {
      const std::size_t i = std::size_t(r.StateIndex(name));
      worst = std::max(worst, std::abs(q[i] - prev[i]));
    }
    prev = q;
  }
  EXPECT_LT(RadToDeg(worst), 0.5);  // (steep rocks move a rocker at up to ~70 deg/s)
}

TEST(RockerBogie, AWheelTurnsInTheWorldByItsRollingWhileItsBogiePitches) {
  // The calibration drive sweeps the bogies: the middle wheel's turn in the world about its axle
  // (its pose from the forward kinematics, the bogie's pitch included) is its rolling distance
  // over its radius, sample by sample; its joint angle alone is not.
  const kinematics::RoverModel& r = RockerBogie();
  TrajectoryOptions o = PresetOptions("calibration", 1);
  o.duration_s = 20;
  const Trajectory t(r, o);
  const int l = r.LinkIndex("wheel_ml"), s = r.StateIndex("wheel_ml");
  const int knuckle = r.joint_parent_link[std::size_t(r.JointIndex("wheel_ml"))];
  std::vector<kinematics::Rigid3d> p0, p1;
  double world = 0, rolled = 0, joint = 0, world_off = 0, joint_off = 0;
  for (double x = 0.005; x <= t.duration_s(); x += 0.005) {
    const std::vector<double> qa = t.StateAt(x - 0.005), qb = t.StateAt(x);
    kinematics::ForwardKinematics(r, qa.data(), &p0);
    kinematics::ForwardKinematics(r, qb.data(), &p1);
    const Vec3d axle = -p1[std::size_t(l)].R.col(0);  // the joint's axis, -x
    world += kinematics::AngleAxisFromRotation(
                 Mat3d(p1[std::size_t(l)].R * p0[std::size_t(l)].R.transpose()))
                 .dot(axle);
    // The mount moves ds along its y and yaws by dh: the knuckle's point c by (-dh c_y, ds +
    // dh c_x), rolled along the wheel's heading.
    const GroundPose g0 = t.GroundAt(x - 0.005), g1 = t.GroundAt(x);
    const double ds = std::hypot(g1.x - g0.x, g1.y - g0.y), dh = g1.heading - g0.heading;
    const Vec3d c = p1[std::size_t(knuckle)].t;
    rolled += Vec3d(-dh * c[1], ds + dh * c[0], 0).dot(p1[std::size_t(knuckle)].R.col(1)) / 0.09;
    joint += qb[std::size_t(s)] - qa[std::size_t(s)];
    world_off = std::max(world_off, std::abs(world - rolled));
    joint_off = std::max(joint_off, std::abs(joint - rolled));
  }
  EXPECT_GT(rolled, 10);
  EXPECT_LT(world_off, 0.01);
  EXPECT_GT(joint_off, 0.1) << "the bogie's swing is not in the joint alone";
}

TEST(RockerBogie, TheCalibrationDriveSweepsEveryJoint) {
  const kinematics::RoverModel& r = RockerBogie();
  const Trajectory t(r, PresetOptions("calibration", 1));
  for (int s = 0; s < r.num_states(); ++s)
    EXPECT_GT(MaxAbs(t, s), DegToRad(5)) << r.state_names[std::size_t(s)];
}

TEST(RockerBogie, ThePerturbationAlternatesOverSteeringAndSuspension) {
  const kinematics::RoverModel& r = RockerBogie();
  Perturbation p;
  p.steer_offset_deg = 2;
  p.roll_offset_deg = 1;
  const kinematics::RoverModel t = Perturb(r, p);
  auto offset_deg = [&](const char* j) {
    return RadToDeg(t.joints[std::size_t(t.JointIndex(j))].zero_offset);
  };
  EXPECT_NEAR(offset_deg("steer_fl"), 2, 1e-12);
  EXPECT_NEAR(offset_deg("steer_fr"), -2, 1e-12);
  EXPECT_NEAR(offset_deg("steer_rl"), 2, 1e-12);
  EXPECT_NEAR(offset_deg("steer_rr"), -2, 1e-12);
  EXPECT_NEAR(offset_deg("rocker_left"), 1, 1e-12);
  EXPECT_NEAR(offset_deg("bogie_left"), -1, 1e-12);
  EXPECT_NEAR(offset_deg("bogie_right"), 1, 1e-12);
  EXPECT_EQ(offset_deg("rocker_right"), 0);  // a mimic: it follows the left one's
  // The default rover as before: front +, rear -.
  const kinematics::RoverModel d = Perturb(Default(), p);
  EXPECT_NEAR(RadToDeg(d.joints[std::size_t(d.JointIndex("rear_steer"))].zero_offset), -2, 1e-12);
  EXPECT_NEAR(RadToDeg(d.joints[std::size_t(d.JointIndex("front_axle_roll"))].zero_offset), 1,
              1e-12);
}

}  // namespace
}  // namespace optikin::sim
