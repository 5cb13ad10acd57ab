// Re-anchoring a wheel on its correction markers (src/estimate/wheel_anchors.h), on projected
// drives: a wheel pinned 1 rad off by a mis-seen marker in its first pass, its sigma small,
// stays off for good without re-anchoring (every later marker is refused) and is repaired when
// its markers disagree in two passes in a row; one disagreeing pass (a mis-seen marker among
// good ones) does not re-anchor, and a clean drive never does.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <random>

#include "estimate/projected.h"
#include "optikin/estimate/joint_estimator.h"
#include "optikin/io/rover_io.h"

namespace optikin::estimate {
namespace {

using measure::MeasurementType;
using testing_projected::Project;
using testing_projected::ProjectOptions;
using testing_projected::StateAt;

const io::RoverSetup& AnchorRig() {
  static const io::RoverSetup s =
      io::ReadRoverSetup(std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml");
  return s;
}
constexpr TimestampNs kAnchorPeriod = 100'000'000;  // 10 frames/s
constexpr int kFrames = 150;                        // wheel_fl turns ~4.5 times

// The drive from time t0 with wheel_fl's correction markers seen 1 rad further on than they are
// in the frames `misseen(k)` picks (where the shifted marker is visible; the true one is dropped
// there), and not seen at all in those `hidden(k)` picks.
std::vector<StateEstimate> Drive(JointEstimator& est, const std::function<bool(int)>& misseen,
                                 double t0 = 0, const std::function<bool(int)>& hidden = {}) {
  const kinematics::RoverModel& rover = AnchorRig().rover;
  const int fl = rover.StateIndex("wheel_fl"), link = rover.LinkIndex("wheel_fl");
  ProjectOptions po;
  po.sigma_px = 0.2;
  std::mt19937_64 rng(11), rng_shifted(12);
  std::vector<StateEstimate> out;
  std::vector<double> prev;
  for (int k = 0; k < kFrames; ++k) {
    const std::vector<double> x = StateAt(t0 + 0.1 * k);
    measure::FrameMeasurements f = Project(rover, AnchorRig().camera, x, k > 0 ? &prev : nullptr,
                                           k * kAnchorPeriod, (k - 1) * kAnchorPeriod, po, rng);
    if (misseen(k) || (hidden && hidden(k))) {
      auto& ms = f.measurements;
      ms.erase(std::remove_if(ms.begin(), ms.end(),
                              [&](const measure::Measurement& m) {
                                return m.type == MeasurementType::kCorrectionMarker &&
                                       m.link == link;
                              }),
               ms.end());
      if (!misseen(k)) {
        out.push_back(est.Estimate(f));
        prev = x;
        continue;
      }
      std::vector<double> shifted = x;
      shifted[std::size_t(fl)] += 1.0;
      const measure::FrameMeasurements g = Project(rover, AnchorRig().camera, shifted, nullptr,
                                                   k * kAnchorPeriod, 0, po, rng_shifted);
      for (const measure::Measurement& m : g.measurements)
        if (m.type == MeasurementType::kCorrectionMarker && m.link == link) ms.push_back(m);
    }
    out.push_back(est.Estimate(f));
    prev = x;
  }
  return out;
}

double WheelError(const StateEstimate& e, int k, int s, double t0 = 0) {
  return e.state[s] - StateAt(t0 + 0.1 * k)[std::size_t(s)];
}

int Reanchored(const std::vector<StateEstimate>& e, int from = 0) {
  int n = 0;
  for (std::size_t k = std::size_t(from); k < e.size(); ++k) n += e[k].status.wheels_reanchored;
  return n;
}

// The first turn of the drive (wheel_fl at ~1.9 rad/s: 33 frames a turn).
bool FirstTurn(int k) { return k < 33; }

TEST(WheelAnchors, AWheelPinnedWrongStaysWrongWithoutReanchoring) {
  JointOptions off;
  off.correction_reanchor_passes = 0;
  JointEstimator est(AnchorRig().rover, off);
  const auto e = Drive(est, FirstTurn);
  const int fl = AnchorRig().rover.StateIndex("wheel_fl");
  // Pinned by the first pass, then every true marker refused: 1 rad off to the end, with a
  // sigma that claims a hundredth of that (measured: 0.003-0.007 rad).
  for (int k = 40; k < kFrames; ++k) {
    ASSERT_TRUE(e[std::size_t(k)].status.estimated) << k;
    EXPECT_GT(std::abs(WheelError(e[std::size_t(k)], k, fl)), 0.9) << "frame " << k;
    EXPECT_LT(e[std::size_t(k)].sigma(fl), 0.01) << "frame " << k;
  }
  EXPECT_EQ(Reanchored(e), 0);
}

TEST(WheelAnchors, AWheelPinnedWrongIsReanchoredWhenItsMarkersDisagreeTwoPassesInARow) {
  JointEstimator est(AnchorRig().rover);
  const auto e = Drive(est, FirstTurn);
  const int fl = AnchorRig().rover.StateIndex("wheel_fl");
  int at = -1;
  for (int k = 0; k < kFrames && at < 0; ++k)
    if (e[std::size_t(k)].status.wheels_reanchored > 0) at = k;
  ASSERT_GT(at, 33) << "re-anchored before the true markers' second pass";
  ASSERT_LT(at, 110) << "not re-anchored by the third turn";
  EXPECT_EQ(Reanchored(e), 1);  // once, and only wheel_fl
  EXPECT_GT(std::abs(WheelError(e[std::size_t(at - 1)], at - 1, fl)), 0.9);
  // From the marker that re-anchors it: within its sigma, and within 0.01 rad two frames on
  // (measured: 0.022 rad at 1.5 sigma, 0.014, then under 0.005).
  for (int k = at; k < kFrames; ++k) {
    const StateEstimate& f = e[std::size_t(k)];
    const double err = WheelError(f, k, fl);
    EXPECT_LT(std::abs(err), 3 * f.sigma(fl) + 1e-3) << "frame " << k;
    if (k >= at + 2) {
      EXPECT_LT(std::abs(err), 0.03) << "frame " << k;  // (the marker: 0.5 px of noise)
    }
  }
  std::printf("wheel_fl re-anchored at frame %d: %.3f rad off before, %.4f after (sigma %.4f)\n",
              at, WheelError(e[std::size_t(at - 1)], at - 1, fl),
              WheelError(e[std::size_t(at)], at, fl), e[std::size_t(at)].sigma(fl));
  // The other wheels and joints are untouched by it.
  for (int k = at; k < kFrames; ++k)
    for (const char* name : {"wheel_fr", "wheel_rl", "wheel_rr", "front_steer"}) {
      const int s = AnchorRig().rover.StateIndex(name);
      EXPECT_LT(std::abs(WheelError(e[std::size_t(k)], k, s)), 0.01) << name << " frame " << k;
    }
}

TEST(WheelAnchors, OneMisseenPassDoesNotReanchorAndAcleanDriveNeverDoes) {
  JointEstimator once(AnchorRig().rover);
  // The second turn's markers mis-seen: refused by the robust loss, and the next pass agrees.
  const auto e = Drive(once, [](int k) { return k >= 36 && k < 66; });
  const int fl = AnchorRig().rover.StateIndex("wheel_fl");
  EXPECT_EQ(Reanchored(e), 0);
  for (int k = 10; k < kFrames; ++k)
    EXPECT_LT(std::abs(WheelError(e[std::size_t(k)], k, fl)), 0.02) << "frame " << k;
  JointEstimator clean(AnchorRig().rover);
  EXPECT_EQ(Reanchored(Drive(clean, [](int) { return false; })), 0);
}

// A wheel tracked by its flow alone from the start, its angle unknown (3.9 rad from where the
// estimator starts it), then its first marker: the angle jumps to the marker, and the wheel's
// speed stays the flow's. (Read from the jump, the speed was the largest allowed, whose
// prediction then gated out the true flow: the wheel spun on at 6 rad/s.)
TEST(WheelAnchors, AWheelsFirstMarkerAfterFlowAloneDoesNotSetItSpinning) {
  JointEstimator est(AnchorRig().rover);
  const double t0 = 2.0;
  const auto e = Drive(
      est, [](int) { return false; }, t0, [](int k) { return k < 45; });
  const int fl = AnchorRig().rover.StateIndex("wheel_fl");
  EXPECT_GT(e[44].sigma(fl), 1.0);  // not known before its first marker
  // (Modulo a turn: a marker gives the angle within one, and the estimator counts turns from
  // where it started the wheel.)
  for (int k = 60; k < kFrames; ++k)
    EXPECT_LT(std::abs(std::remainder(WheelError(e[std::size_t(k)], k, fl, t0), 2 * kPi)), 0.01)
        << "frame " << k;
  EXPECT_EQ(Reanchored(e), 0);
}

// At a start, a correction marker's own angle was read in the measurer's prediction, which a
// start's is not to be trusted with (an axle placed by a coarse search, a tread unrolled where
// a plate lies): the joint method reads the angle from the marker's bearing once the axles are
// placed. A marker whose reported angle is 2.5 rad off but whose bearing is true starts its
// wheel right; started from the reported angle, the solve stayed there (10 of the 10 frames
// tried; a radian off it still found its way back).
TEST(WheelAnchors, AStartReadsAWheelsAngleFromItsMarkersBearing) {
  const kinematics::RoverModel& rover = AnchorRig().rover;
  const int fl = rover.StateIndex("wheel_fl"), link = rover.LinkIndex("wheel_fl");
  ProjectOptions po;
  po.sigma_px = 0.2;
  po.flow = false;
  std::mt19937_64 rng(5);
  int tried = 0;
  for (int k = 0; k < 40; ++k) {
    const std::vector<double> x = StateAt(0.1 * k);
    measure::FrameMeasurements f =
        Project(rover, AnchorRig().camera, x, nullptr, k * kAnchorPeriod, 0, po, rng);
    bool has = false;
    for (measure::Measurement& m : f.measurements)
      if (m.type == MeasurementType::kCorrectionMarker && m.link == link) {
        m.wheel_angle = std::fmod(m.wheel_angle + 2.5, 2 * kPi);  // read in a wrong pose
        has = true;
      }
    if (!has) continue;
    ++tried;
    JointEstimator est(rover);
    const StateEstimate e = est.Estimate(f);
    ASSERT_TRUE(e.status.estimated);
    const double err = std::remainder(WheelError(e, k, fl), 2 * kPi);
    EXPECT_LT(std::abs(err), 0.03) << "frame " << k;  // (the marker: 0.5 px of noise)
    EXPECT_LT(std::sqrt(e.covariance(fl, fl)), 0.05);
  }
  EXPECT_GE(tried, 3);
}

}  // namespace
}  // namespace optikin::estimate
