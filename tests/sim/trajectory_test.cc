// Trajectories: bounded, smooth, deterministic, and wheel angles consistent with the driving.
#include "optikin/sim/trajectory.h"

#include <gtest/gtest.h>

#include <cmath>

#include "optikin/core/error.h"
#include "optikin/io/rover_io.h"

namespace optikin::sim {
namespace {

const kinematics::RoverModel& Rover() {
  static const kinematics::RoverModel r =
      io::ReadRover(std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml");
  return r;
}

TEST(Trajectory, StaysWithinTheDrivingEnvelope) {
  const auto& r = Rover();
  const Trajectory t(r, PresetOptions("dataset1", 3));
  EXPECT_DOUBLE_EQ(t.duration_s(), 82);
  double max_roll = 0, max_h = 0, max_steer = 0;
  for (double s = 0; s <= 82; s += 0.05) {
    const auto q = t.StateAt(s);
    max_roll = std::max({max_roll, std::abs(q[0]), std::abs(q[2])});
    max_h = std::max({max_h, std::abs(q[1]), std::abs(q[3])});
    max_steer = std::max(max_steer, std::abs(q[4]));
    EXPECT_NEAR(q[5], -q[4], 1e-12) << "double Ackermann: the rear steers opposite";
  }
  EXPECT_LE(max_roll, DegToRad(12) + 1e-9);
  EXPECT_GT(max_roll, DegToRad(3));
  EXPECT_LE(max_h, 0.04 + 1e-9);
  EXPECT_LE(max_steer, DegToRad(30) + 1e-9);
  EXPECT_GT(max_steer, DegToRad(10));
}

TEST(Trajectory, WheelsRollWithTheRover) {
  const auto& r = Rover();
  TrajectoryOptions o = PresetOptions("short", 5);
  o.roughness = 0;
  const Trajectory t(r, o);
  // Distance driven by the mount against the wheels' mean rolled arc: equal when driving straight,
  // close otherwise (the mount is at the turning circle's centre line).
  const GroundPose g0 = t.GroundAt(0), g1 = t.GroundAt(10);
  double path = 0;
  GroundPose prev = g0;
  for (double s = 0.01; s <= 10; s += 0.01) {
    const GroundPose g = t.GroundAt(s);
    path += std::hypot(g.x - prev.x, g.y - prev.y);
    prev = g;
  }
  const auto q = t.StateAt(10);
  const double mean_arc = 0.11 * (q[6] + q[7] + q[8] + q[9]) / 4;
  EXPECT_GT(path, 1.0);
  EXPECT_NEAR(mean_arc, path, 0.05 * path);
  (void)g1;
}

TEST(Trajectory, OuterWheelsRollFurtherInATurn) {
  const auto& r = Rover();
  TrajectoryOptions o = PresetOptions("calibration", 1);  // steers left for the first 20 s
  const Trajectory t(r, o);
  const auto q = t.StateAt(15);
  EXPECT_GT(q[4], 0.1);          // turning left
  EXPECT_GT(q[7], q[6] * 1.05);  // front right (outer) beyond front left (inner)
  EXPECT_GT(q[9], q[8] * 1.05);
}

TEST(Trajectory, SameSeedSameMotion) {
  const auto& r = Rover();
  const Trajectory a(r, PresetOptions("short", 9)), b(r, PresetOptions("short", 9)),
      c(r, PresetOptions("short", 10));
  EXPECT_EQ(a.StateAt(4.2), b.StateAt(4.2));
  EXPECT_NE(a.StateAt(4.2), c.StateAt(4.2));
}

TEST(Trajectory, CalibrationPresetExcitesEveryJoint) {
  const auto& r = Rover();
  const Trajectory t(r, PresetOptions("calibration", 1));
  std::vector<double> lo(10, 1e9), hi(10, -1e9);
  for (double s = 0; s <= t.duration_s(); s += 0.1) {
    const auto q = t.StateAt(s);
    for (int i = 0; i < 6; ++i) {
      lo[std::size_t(i)] = std::min(lo[std::size_t(i)], q[std::size_t(i)]);
      hi[std::size_t(i)] = std::max(hi[std::size_t(i)], q[std::size_t(i)]);
    }
  }
  for (int i = 0; i < 6; ++i)
    EXPECT_GT(hi[std::size_t(i)] - lo[std::size_t(i)], 0.07) << r.state_names[std::size_t(i)];
}

TEST(Trajectory, UnknownPresetIsAUsageError) {
  EXPECT_THROW(PresetOptions("dataset4", 1), UsageError);
}

}  // namespace
}  // namespace optikin::sim
