// Marker layouts other than the default rover's: a steering joint seen only through tags on its
// Ackermann knuckles (the mimics of the steering joint), with and without markers on the axle
// itself. The sequential method places the steering joint through the knuckles' kingpin planes;
// the joint method starts without the sequential one where that cannot run (a coarse search);
// the calibrator recovers the steering joint's zero offset through the mimics.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "estimate/projected.h"
#include "optikin/calibrate/calibrator.h"
#include "optikin/core/error.h"
#include "optikin/estimate/joint_estimator.h"
#include "optikin/estimate/sequential_estimator.h"
#include "optikin/io/rover_io.h"
#include "optikin/sim/synth.h"

namespace optikin::estimate {
namespace {

using testing_projected::Project;
using testing_projected::ProjectOptions;

kinematics::Link& LinkNamed(kinematics::RoverModel* r, const std::string& name) {
  return r->links[std::size_t(r->LinkIndex(name))];
}

// The default rover with its front steering linkage bare and a tag on each front knuckle,
// inboard of its wheel; `axle_markers` false also strips the front axle of its tags and colour
// markers (the knuckles' tags then carry the axle's roll and height too).
kinematics::RoverModel KnuckleRover(bool axle_markers) {
  kinematics::RoverModel r = testing_projected::DefaultRig().rover;
  LinkNamed(&r, "front_steer_link").colour_markers.clear();
  int id = 10;
  for (const char* side : {"fl", "fr"}) {
    kinematics::AprilTagMarker t;
    t.id = id++;
    t.size = 0.05;
    const double inboard = side[1] == 'l' ? 0.08 : -0.08;
    t.link_from_tag.t = Vec3d(inboard, 0.02, 0.02);
    LinkNamed(&r, std::string("wheel_") + side + "_knuckle").tags.push_back(t);
  }
  if (!axle_markers) {
    LinkNamed(&r, "front_axle").tags.clear();
    LinkNamed(&r, "front_axle").colour_markers.clear();
  }
  EXPECT_EQ(r.Finalize(), "");
  return r;
}

// The shared drive with the front steering moved by `steer_offset` [rad].
std::vector<double> LayoutStateAt(const kinematics::RoverModel& r, double t, double steer_offset) {
  std::vector<double> x = testing_projected::StateAt(t);
  x[std::size_t(r.StateIndex("front_steer"))] += steer_offset;
  return x;
}

template <typename Est>
std::vector<StateEstimate> RunLayout(Est& est, const kinematics::RoverModel& r, int frames,
                                     double steer_offset) {
  ProjectOptions po;
  po.sigma_px = 0;
  po.correction_sigma_px = 0;
  po.flow_sigma_px = 0;
  std::mt19937_64 rng(3);
  std::vector<StateEstimate> out;
  std::vector<double> prev;
  constexpr TimestampNs kStep = 100'000'000;
  for (int k = 0; k < frames; ++k) {
    const std::vector<double> x = LayoutStateAt(r, 0.1 * k, steer_offset);
    const auto f = Project(r, testing_projected::DefaultRig().camera, x, k > 0 ? &prev : nullptr,
                           k * kStep, (k - 1) * kStep, po, rng);
    out.push_back(est.Estimate(f));
    prev = x;
  }
  return out;
}

void ExpectExact(const kinematics::RoverModel& r, const std::vector<StateEstimate>& estimates,
                 double steer_offset, double tolerance) {
  for (std::size_t k = 0; k < estimates.size(); ++k) {
    ASSERT_TRUE(estimates[k].status.estimated) << k << " " << estimates[k].status.message;
    const std::vector<double> x = LayoutStateAt(r, 0.1 * double(k), steer_offset);
    for (int s = 0; s < r.num_states(); ++s)
      EXPECT_NEAR(estimates[k].state[s], x[std::size_t(s)], tolerance)
          << "frame " << k << " " << r.state_names[std::size_t(s)];
  }
}

TEST(MarkerLayouts, TheSequentialMethodPlacesSteeringThroughItsKnuckles) {
  const kinematics::RoverModel r = KnuckleRover(true);
  SequentialEstimator est(r);
  const auto estimates = RunLayout(est, r, 5, 0.3);
  ExpectExact(r, estimates, 0.3, 1e-6);
  EXPECT_TRUE(estimates[0].observed[std::size_t(r.StateIndex("front_steer"))]);
}

TEST(MarkerLayouts, TheJointMethodPlacesSteeringThroughItsKnuckles) {
  const kinematics::RoverModel r = KnuckleRover(true);
  JointEstimator est(r);
  ExpectExact(r, RunLayout(est, r, 5, 0.3), 0.3, 1e-6);
}

TEST(MarkerLayouts, KnucklesAloneAreRefusedByTheSequentialMethodNamingWhy) {
  const kinematics::RoverModel r = KnuckleRover(false);
  try {
    SequentialEstimator est(r);
    FAIL() << "expected UnsupportedError";
  } catch (const UnsupportedError& e) {
    EXPECT_NE(std::string(e.what()).find("wheel_fl_knuckle"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("two new revolute joints"), std::string::npos) << e.what();
  }
}

// From rest the steering at 0.5 rad (its limit 0.6) is outside the basin; the coarse search
// finds it, and exact data give the exact state from the first frame on.
TEST(MarkerLayouts, TheJointMethodStartsWithoutTheSequentialOne) {
  const kinematics::RoverModel r = KnuckleRover(false);
  JointEstimator est(r);
  const auto estimates = RunLayout(est, r, 5, 0.5);
  EXPECT_TRUE(estimates[0].status.initialised);
  ExpectExact(r, estimates, 0.5, 1e-6);
}

// The default rover steered to 0.5 rad (its inner front wheel 50 deg about its kingpin): in the
// second frame no wheel's speed is known, and the front-left wheel's tracks start 0.2 rad (many
// sigma) from the prediction. The solve starts the wheel where its tracks put it; from the
// prediction it settled 1.1 rad off in the flat of the tracks' robust loss.
TEST(MarkerLayouts, AWheelWhoseSpeedIsNotKnownYetStartsWhereItsTracksPutIt) {
  const kinematics::RoverModel& r = testing_projected::DefaultRig().rover;
  JointEstimator est(r);
  ExpectExact(r, RunLayout(est, r, 4, 0.5), 0.5, 1e-6);
}

TEST(MarkerLayouts, TheCalibratorFindsASteeringOffsetSeenOnlyThroughKnuckles) {
  const kinematics::RoverModel nominal = KnuckleRover(true);
  sim::Perturbation p;
  p.steer_offset_deg = 2;
  const kinematics::RoverModel truth = sim::Perturb(nominal, p);
  ProjectOptions po;
  po.correction = false;
  po.flow = false;
  std::mt19937_64 rng(5);
  std::vector<calibrate::CalibrationFrame> frames;
  const int n = nominal.num_states();
  for (int k = 0; k < 60; ++k) {
    const double t = 0.25 * k;
    std::vector<double> q = LayoutStateAt(nominal, t, 0);
    q[std::size_t(nominal.StateIndex("front_steer"))] = 0.45 * std::sin(2 * kPi * t / 7);
    calibrate::CalibrationFrame f;
    f.measurements = Project(truth, testing_projected::DefaultRig().camera, q, nullptr,
                             TimestampNs(t * 1e9), 0, po, rng);
    f.start = Eigen::VectorXd::Constant(n, NAN);
    f.reference = Eigen::VectorXd::Constant(n, NAN);
    f.reference_sigma = Eigen::VectorXd::Constant(n, NAN);
    for (int s = 0; s < n; ++s) {
      f.reference[s] = q[std::size_t(s)];
      f.reference_sigma[s] = 1e-3;
    }
    frames.push_back(std::move(f));
  }
  calibrate::CalibrationOptions co;
  co.offsets = std::vector<std::string>{"front_steer", "rear_steer"};
  co.camera = false;
  const calibrate::CalibrationResult res = calibrate::Calibrate(nominal, frames, co);
  EXPECT_TRUE(res.converged);
  EXPECT_NEAR(res.rover.joints[std::size_t(nominal.JointIndex("front_steer"))].zero_offset,
              DegToRad(2), 1e-6);
  EXPECT_NEAR(res.rover.joints[std::size_t(nominal.JointIndex("rear_steer"))].zero_offset,
              DegToRad(-2), 1e-6);
}

}  // namespace
}  // namespace optikin::estimate
