// The wheels against each other (src/estimate/wheel_consensus.h): under a rigid motion without
// side slip, the others say how far each wheel turned; a wheel whose flow locked onto its
// tread's pattern a grouser off is moved by them, and a wheel that only slips keeps its flow.
#include "estimate/wheel_consensus.h"

#include <gtest/gtest.h>

#include <random>
#include <string>

#include "estimate/projected.h"
#include "optikin/estimate/joint_estimator.h"
#include "optikin/io/rover_io.h"

namespace optikin::estimate {
namespace {

// Each wheel's rotation [rad] for the mount turning by `omega_dt` about the instantaneous
// centre the double Ackermann steering `steer` puts on the mount's x axis (straight: moving
// `forward` [m] along y), at the rover's pose for that steering.
std::map<int, double> RollingWheels(double steer, double forward) {
  const kinematics::RoverModel& r = testing_projected::DefaultRig().rover;
  std::vector<double> q(std::size_t(r.num_states()), 0.0);
  q[std::size_t(r.StateIndex("front_steer"))] = steer;
  q[std::size_t(r.StateIndex("rear_steer"))] = -steer;
  KinematicsJacobian kin(r);
  kin.Update(q.data());
  std::map<int, double> out;
  for (const char* name : {"wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"}) {
    const int j = r.JointIndex(name), l = r.joint_child_link[std::size_t(j)];
    const Rigid3d& pose = kin.mount_from_link(l);
    const Eigen::Vector2d p = pose.t.head<2>(), lateral = pose.R.col(0).head<2>().normalized();
    const Eigen::Vector2d heading(-lateral.y(), lateral.x());
    Eigen::Vector2d v(0, forward);
    if (steer != 0) {
      const double xc = -0.30 / std::tan(steer), omega = forward / -xc;
      v = omega * Eigen::Vector2d(-p.y(), p.x() - xc);
    }
    out[j] = v.dot(heading) / r.links[std::size_t(l)].wheel->radius;  // axis -x: forward is +
  }
  return out;
}

TEST(WheelConsensus, TheOthersSayHowFarEachWheelTurned) {
  const kinematics::RoverModel& r = testing_projected::DefaultRig().rover;
  for (const double steer : {0.0, 0.3, -0.45}) {
    SCOPED_TRACE(steer);
    std::vector<double> q(std::size_t(r.num_states()), 0.0);
    q[std::size_t(r.StateIndex("front_steer"))] = steer;
    q[std::size_t(r.StateIndex("rear_steer"))] = -steer;
    KinematicsJacobian kin(r);
    kin.Update(q.data());
    const std::map<int, double> truth = RollingWheels(steer, 0.02);
    const std::map<int, double> others = ConsensusRotations(r, kin, kin, truth);
    ASSERT_EQ(others.size(), 4u);
    for (const auto& [j, angle] : truth) EXPECT_NEAR(others.at(j), angle, 1e-9) << j;
    // One wheel a grouser off: the others still say where it is, and it is not among theirs.
    std::map<int, double> locked = truth;
    const int fl = r.JointIndex("wheel_fl");
    locked[fl] -= 2 * kPi / 16;
    const std::map<int, double> again = ConsensusRotations(r, kin, kin, locked);
    EXPECT_NEAR(again.at(fl), truth.at(fl), 1e-9);
  }
}

TEST(WheelConsensus, AWheelStuckOnSomethingStandingStillIsAgainstTheOthers) {
  // Straight ahead, every wheel 0.2 rad a frame; the front-left's tracks found a shadow standing
  // still on its tread (0.01 rad): against the others, as a lock a grouser off is. Slower than
  // them but turning (a skid) it is neither with nor against them.
  const kinematics::RoverModel& r = testing_projected::DefaultRig().rover;
  const std::vector<double> q(std::size_t(r.num_states()), 0.0);
  KinematicsJacobian kin(r);
  kin.Update(q.data());
  std::map<int, double> implied = RollingWheels(0, 0.022);  // 0.2 rad on r = 0.11 m
  const int fl = r.JointIndex("wheel_fl");
  implied[fl] = 0.01;
  const auto others = ConsensusRotations(r, kin, kin, implied);
  auto verdict = ConsensusVerdicts(r, implied, others, 1.0 / 3, 0.03);
  EXPECT_FALSE(verdict.at(fl).first);
  EXPECT_TRUE(verdict.at(fl).second);
  EXPECT_TRUE(verdict.at(r.JointIndex("wheel_rr")).first);
  implied[fl] = 0.12;
  verdict = ConsensusVerdicts(r, implied, ConsensusRotations(r, kin, kin, implied), 1.0 / 3, 0.03);
  EXPECT_FALSE(verdict.at(fl).second);
}

TEST(WheelConsensus, AWheelOnAPitchingBogieTurnsByItsRollingLessTheBogiesTurn) {
  // The rocker-bogie driving straight while its left bogie pitches by 0.05 rad: each wheel turns
  // in the world by its rolling; the joints of the wheels on that bogie by 0.05 rad less.
  const kinematics::RoverModel r =
      io::ReadRover(std::string(OPTIKIN_SOURCE_DIR) + "/calib/rocker_bogie.yaml");
  std::vector<double> q0(std::size_t(r.num_states()), 0.0), q1 = q0;
  q1[std::size_t(r.StateIndex("bogie_left"))] = 0.05;
  KinematicsJacobian before(r), after(r);
  before.Update(q0.data());
  after.Update(q1.data());
  const double rolled = 0.02 / 0.09;  // 2 cm on wheels of 9 cm
  std::map<int, double> truth;
  for (const char* name :
       {"wheel_fl", "wheel_fr", "wheel_ml", "wheel_mr", "wheel_rl", "wheel_rr"}) {
    const int j = r.JointIndex(name), parent = r.joint_parent_link[std::size_t(j)];
    const double turn = kinematics::ParentTurnAboutAxis(r, j, before.mount_from_link(parent),
                                                        after.mount_from_link(parent));
    const bool on_bogie = std::string(name) == "wheel_ml" || std::string(name) == "wheel_rl";
    // The joint axis is -x, the bogie turns about +x: its turn is -0.05 in the joint's sense.
    EXPECT_NEAR(turn, on_bogie ? -0.05 : 0.0, 1e-9) << name;
    truth[j] = rolled - turn;
  }
  const std::map<int, double> others = ConsensusRotations(r, before, after, truth);
  ASSERT_EQ(others.size(), 6u);
  for (const auto& [j, angle] : truth)
    EXPECT_NEAR(others.at(j), angle, 1e-3) << r.joints[std::size_t(j)].name;
}

// A drive in which the front-left wheel's tracks always match its tread a grouser behind (one
// spacing, 0.39 rad, less than the truth each frame): with the check it follows the others; without
// it the lock is learnt as its speed at the start and it loses a spacing every frame.
TEST(WheelConsensus, AWheelWhoseFlowLockedAGrouserOffFollowsTheOthers) {
  const kinematics::RoverModel& r = testing_projected::DefaultRig().rover;
  const int s = r.StateIndex("wheel_fl"), fl = r.LinkIndex("wheel_fl");
  const double period = 2 * kPi / 16;
  const auto drift = [&](bool consensus) {
    JointOptions o;
    o.wheel_consensus = consensus;
    JointEstimator est(r, o);
    testing_projected::ProjectOptions po;
    po.correction = false;
    po.flow_sigma_px = 0.1;
    std::mt19937_64 rng(9);
    std::vector<double> prev;
    double start_error = 0, worst = 0;
    constexpr TimestampNs kStep = 100'000'000;
    for (int k = 0; k < 12; ++k) {
      const std::vector<double> x = testing_projected::StateAt(0.1 * k);
      measure::FrameMeasurements f =
          testing_projected::Project(r, testing_projected::DefaultRig().camera, x,
                                     k > 0 ? &prev : nullptr, k * kStep, (k - 1) * kStep, po, rng);
      if (k > 0) {
        // The locked wheel's tracks: as if it had turned a spacing less.
        std::vector<double> locked = x;
        locked[std::size_t(s)] -= period;
        const measure::FrameMeasurements g =
            testing_projected::Project(r, testing_projected::DefaultRig().camera, locked, &prev,
                                       k * kStep, (k - 1) * kStep, po, rng);
        auto& ms = f.measurements;
        ms.erase(std::remove_if(ms.begin(), ms.end(),
                                [&](const measure::Measurement& m) {
                                  return m.type == measure::MeasurementType::kFlow && m.link == fl;
                                }),
                 ms.end());
        for (const measure::Measurement& m : g.measurements)
          if (m.type == measure::MeasurementType::kFlow && m.link == fl) ms.push_back(m);
      }
      const StateEstimate e = est.Estimate(f);
      prev = x;
      const double err = e.state[s] - x[std::size_t(s)];
      if (k == 0) start_error = err;
      worst = std::max(worst, std::abs(err - start_error));
    }
    return worst;
  };
  const double with = drift(true), without = drift(false);
  std::printf("a wheel locked a grouser off: drift %.3f rad with the others, %.3f without\n", with,
              without);
  // The drive's wheels turn 1.85-2.05 rad/s whatever the steering, so they slip against each
  // other by up to a tenth: 0.13 rad over the 11 frames moved by the others.
  EXPECT_LT(with, 0.2);
  EXPECT_GT(without, 1.0);
}

}  // namespace
}  // namespace optikin::estimate
