// The fixed-lag smoother (optikin/estimate/smoother.h). On a linear-Gaussian chain, whose
// lag-one pairs a Kalman filter gives exactly, the backward pass must give the batch solution
// of the whole chain: its means and (where the filter did not know the value) its covariances.
// Then what the joint estimator's heuristics need: a state carried by the prediction gains
// nothing from later frames, a chain is cut where a frame is not tied to the one before, the
// fixed-lag buffer hands every frame out in order with bounded memory. End to end: a wheel whose
// correction marker is first seen two turns into a projected drive is known from its first
// frame once smoothed, within its sigma.
#include "optikin/estimate/smoother.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>

#include "estimate/projected.h"
#include "optikin/estimate/joint_estimator.h"
#include "optikin/io/rover_io.h"

namespace optikin::estimate {
namespace {

// A 2-state random walk x_k = x_(k-1) + w, w ~ N(0, Q), started from N(0, P0), with z_k = x_k + v,
// v ~ N(0, R), seen in the frames `seen` picks: each frame's lag-one pair from a Kalman filter
// on (x_(k-1), x_k), as the joint estimator's per-frame problem gives it.
struct Chain {
  std::vector<SmootherFrame> frames;
  Eigen::Matrix2d p0, q, r;
  std::vector<Eigen::Vector2d> z;
  std::vector<bool> seen;
};

Chain MakeChain(int count, double p0, double q, double r, int seed,
                const std::function<bool(int)>& seen) {
  Chain c;
  c.p0 = p0 * Eigen::Matrix2d::Identity();
  c.q << q, 0.3 * q, 0.3 * q, 0.5 * q;
  c.r << r, 0.2 * r, 0.2 * r, 2 * r;
  std::mt19937_64 rng{std::uint64_t(seed)};
  std::normal_distribution<double> g(0, 1);
  const Eigen::Matrix2d lq = c.q.llt().matrixL(), lr = c.r.llt().matrixL();
  Eigen::Vector2d x(0.3, -0.2), mean = Eigen::Vector2d::Zero();
  Eigen::Matrix2d cov = c.p0;
  for (int k = 0; k < count; ++k) {
    if (k > 0) x += lq * Eigen::Vector2d(g(rng), g(rng));
    const bool s = seen(k);
    c.seen.push_back(s);
    c.z.push_back(x + lr * Eigen::Vector2d(g(rng), g(rng)));
    SmootherFrame f;
    f.timestamp_ns = TimestampNs(k) * 100'000'000;
    f.has_estimate = true;
    StateEstimate& e = f.estimate;
    e.observed = {true, true};
    if (k == 0) {
      // The first frame: the prior, updated.
      Eigen::Vector2d m = mean;
      Eigen::Matrix2d p = cov;
      if (s) {
        const Eigen::Matrix2d gain = p * (p + c.r).inverse();
        m += gain * (c.z[0] - m);
        p = (Eigen::Matrix2d::Identity() - gain) * p;
      }
      e.state = m;
      e.covariance = p;
    } else {
      // The pair (x_prev, x): prior [[P, P], [P, P + Q]], then z on x.
      Eigen::Vector4d m;
      m << mean, mean;
      Eigen::Matrix4d p;
      p << cov, cov, cov, cov + c.q;
      if (s) {
        Eigen::Matrix<double, 2, 4> h = Eigen::Matrix<double, 2, 4>::Zero();
        h.rightCols<2>().setIdentity();
        const Eigen::Matrix2d innovation = h * p * h.transpose() + c.r;
        const Eigen::Matrix<double, 4, 2> gain = p * h.transpose() * innovation.inverse();
        m += gain * (c.z[std::size_t(k)] - h * m);
        p = (Eigen::Matrix4d::Identity() - gain * h) * p;
      }
      e.previous_timestamp_ns = TimestampNs(k - 1) * 100'000'000;
      e.previous_state = m.head<2>();
      e.previous_covariance = p.topLeftCorner<2, 2>();
      e.previous_cross_covariance = p.topRightCorner<2, 2>();
      e.previous_tied = {true, true};
      e.state = m.tail<2>();
      e.covariance = p.bottomRightCorner<2, 2>();
    }
    mean = e.state;
    cov = e.covariance;
    c.frames.push_back(f);
  }
  return c;
}

// The whole chain solved at once: the smoothed means and covariances.
void Batch(const Chain& c, std::vector<Eigen::Vector2d>* mean, std::vector<Eigen::Matrix2d>* cov) {
  const int n = int(c.frames.size());
  Eigen::MatrixXd info = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(2 * n);
  info.block<2, 2>(0, 0) += c.p0.inverse();
  const Eigen::Matrix2d qi = c.q.inverse(), ri = c.r.inverse();
  for (int k = 1; k < n; ++k) {
    info.block<2, 2>(2 * k, 2 * k) += qi;
    info.block<2, 2>(2 * k - 2, 2 * k - 2) += qi;
    info.block<2, 2>(2 * k, 2 * k - 2) -= qi;
    info.block<2, 2>(2 * k - 2, 2 * k) -= qi;
  }
  for (int k = 0; k < n; ++k)
    if (c.seen[std::size_t(k)]) {
      info.block<2, 2>(2 * k, 2 * k) += ri;
      rhs.segment<2>(2 * k) += ri * c.z[std::size_t(k)];
    }
  const Eigen::MatrixXd p = info.inverse();
  const Eigen::VectorXd m = p * rhs;
  for (int k = 0; k < n; ++k) {
    mean->push_back(m.segment<2>(2 * k));
    cov->push_back(p.block<2, 2>(2 * k, 2 * k));
  }
}

bool EverySecondFrameFromTen(int k) { return k >= 10 && k % 2 == 0; }

TEST(Smoother, ALinearGaussianChainGetsTheBatchSolution) {
  // Variances beyond 0.01 throughout: nothing is floored (below).
  Chain c = MakeChain(40, 4.0, 0.08, 0.5, 3, EverySecondFrameFromTen);
  std::vector<Eigen::Vector2d> mean;
  std::vector<Eigen::Matrix2d> cov;
  Batch(c, &mean, &cov);
  std::vector<SmootherFrame> frames = c.frames;
  SmoothBackward({0, 1}, &frames);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    EXPECT_LT((frames[k].estimate.state - mean[k]).norm(), 1e-9) << "frame " << k;
    EXPECT_LT((frames[k].estimate.covariance - cov[k]).norm(), 1e-9) << "frame " << k;
  }
  // The first ten frames saw nothing: filtered, their values are the prior's (sd 2); smoothed,
  // the later frames place them.
  EXPECT_GT(c.frames[0].estimate.covariance(0, 0), 3.9);
  EXPECT_LT(frames[0].estimate.covariance(0, 0), 2.0);
}

TEST(Smoother, OnlyTheStatesAskedForAreSmoothed) {
  Chain c = MakeChain(30, 4.0, 0.08, 0.5, 4, EverySecondFrameFromTen);
  std::vector<SmootherFrame> frames = c.frames;
  SmoothBackward({1}, &frames);
  std::vector<SmootherFrame> both = c.frames;
  SmoothBackward({0, 1}, &both);
  int moved = 0;
  for (std::size_t k = 0; k + 1 < frames.size(); ++k) {
    EXPECT_EQ(frames[k].estimate.state[0], c.frames[k].estimate.state[0]);
    EXPECT_EQ(frames[k].estimate.covariance(0, 0), c.frames[k].estimate.covariance(0, 0));
    EXPECT_EQ(frames[k].estimate.covariance(0, 1), 0.0);  // (the smoothed and the others)
    moved += frames[k].estimate.state[1] != c.frames[k].estimate.state[1];
    // (state 1 alone ignores what state 0's later frames say of it through their correlation)
    EXPECT_NEAR(frames[k].estimate.state[1], both[k].estimate.state[1], 0.5);
  }
  EXPECT_GT(moved, 20);  // (a frame followed by one without a measurement learns nothing)
  EXPECT_EQ(frames.back().estimate.state, c.frames.back().estimate.state);
}

TEST(Smoother, AVarianceTheFilterKnewIsNotReportedSmaller) {
  // Small noise: every filtered variance from frame 10 on is under 0.01.
  Chain c = MakeChain(40, 4.0, 1e-5, 1e-4, 5, EverySecondFrameFromTen);
  std::vector<Eigen::Vector2d> mean;
  std::vector<Eigen::Matrix2d> cov;
  Batch(c, &mean, &cov);
  std::vector<SmootherFrame> frames = c.frames;
  SmoothBackward({0, 1}, &frames);
  int floored = 0;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    EXPECT_LT((frames[k].estimate.state - mean[k]).norm(), 1e-9) << "frame " << k;
    for (int s = 0; s < 2; ++s) {
      const double filtered = c.frames[k].estimate.covariance(s, s);
      const double expected = filtered < 0.01 ? std::max(filtered, cov[k](s, s)) : cov[k](s, s);
      EXPECT_NEAR(frames[k].estimate.covariance(s, s), expected, 1e-12 + 1e-9 * expected)
          << "frame " << k;
      floored += filtered < 0.01 && cov[k](s, s) < filtered - 1e-15;
    }
    EXPECT_GT(frames[k].estimate.covariance.determinant(), 0) << "frame " << k;
  }
  EXPECT_GT(floored, 20);
  // Before the first measurement the filter did not know the values: those are the batch's.
  EXPECT_NEAR(frames[3].estimate.covariance(0, 0), cov[3](0, 0), 1e-12);
  EXPECT_LT(frames[3].estimate.covariance(0, 0), 0.01);
}

TEST(Smoother, AStateCarriedByThePredictionGainsNothingWhenItWasKnown) {
  // Known: variances under 0.01.
  Chain c = MakeChain(30, 4.0, 1e-5, 1e-4, 6, [](int k) { return k % 2 == 0; });
  c.frames[20].estimate.previous_tied = {false, true};
  std::vector<SmootherFrame> frames = c.frames;
  SmoothBackward({0, 1}, &frames);
  EXPECT_EQ(frames[19].estimate.state[0], c.frames[19].estimate.state[0]);
  EXPECT_EQ(frames[19].estimate.covariance(0, 0), c.frames[19].estimate.covariance(0, 0));
  EXPECT_NE(frames[19].estimate.state[1], c.frames[19].estimate.state[1]);
  // Further back, the chain goes on from there.
  EXPECT_NE(frames[17].estimate.state[0], c.frames[17].estimate.state[0]);
}

TEST(Smoother, AStateCarriedByThePredictionMovesWithTheLaterFramesWhenNotKnown) {
  // Nothing seen before frame 10: the values there are not known (variance over 0.01).
  Chain c = MakeChain(30, 4.0, 0.08, 0.5, 7, EverySecondFrameFromTen);
  c.frames[5].estimate.previous_tied = {false, false};
  std::vector<SmootherFrame> frames = c.frames;
  SmoothBackward({0, 1}, &frames);
  const StateEstimate& f5 = c.frames[5].estimate;
  const Eigen::Vector2d step = f5.state - f5.previous_state;  // the filter's own step
  EXPECT_LT((frames[4].estimate.state - (frames[5].estimate.state - step)).norm(), 1e-12);
  for (int s = 0; s < 2; ++s)
    EXPECT_NEAR(frames[4].estimate.covariance(s, s),
                frames[5].estimate.covariance(s, s) + c.frames[4].estimate.covariance(s, s), 1e-12);
}

TEST(Smoother, AChainIsCutWhereAFrameIsNotTiedToTheOneBefore) {
  Chain c = MakeChain(30, 4.0, 0.08, 0.5, 8, [](int k) { return k % 3 == 0; });
  std::vector<SmootherFrame> cut = c.frames;
  cut[15].estimate.previous_timestamp_ns += 1;  // another frame's previous state
  cut[22].has_estimate = false;                 // a failed frame
  cut[22].status = "failed";
  SmoothBackward({0, 1}, &cut);
  std::vector<SmootherFrame> first(c.frames.begin(), c.frames.begin() + 15);
  SmoothBackward({0, 1}, &first);
  for (std::size_t k = 0; k < 15; ++k)
    EXPECT_LT((cut[k].estimate.state - first[k].estimate.state).norm(), 1e-12) << "frame " << k;
  std::vector<SmootherFrame> second(c.frames.begin() + 15, c.frames.begin() + 22);
  SmoothBackward({0, 1}, &second);
  for (std::size_t k = 0; k < second.size(); ++k)
    EXPECT_LT((cut[15 + k].estimate.state - second[k].estimate.state).norm(), 1e-12);
  EXPECT_EQ(cut[21].estimate.state, c.frames[21].estimate.state);  // the end of its chain
  EXPECT_FALSE(cut[22].has_estimate);
}

TEST(Smoother, TheFixedLagBufferHandsOutEveryFrameInOrderWithBoundedMemory) {
  Chain c = MakeChain(57, 4.0, 0.08, 0.5, 9, EverySecondFrameFromTen);
  c.frames[30].has_estimate = false;
  c.frames[30].status = "no_measurements";
  FixedLagSmoother lagged({0, 1}, 5);
  std::vector<SmootherFrame> out;
  for (const SmootherFrame& f : c.frames) {
    for (SmootherFrame& d : lagged.Push(f)) out.push_back(std::move(d));
    EXPECT_LT(lagged.held(), 10u);
  }
  for (SmootherFrame& d : lagged.Flush()) out.push_back(std::move(d));
  ASSERT_EQ(out.size(), c.frames.size());
  for (std::size_t k = 0; k < out.size(); ++k)
    EXPECT_EQ(out[k].timestamp_ns, c.frames[k].timestamp_ns);
  EXPECT_EQ(out[30].status, "no_measurements");
  EXPECT_FALSE(out[30].has_estimate);
  // Each frame used at least 5 later ones: within half a sd of the whole log's answer (what
  // the frames beyond say reaches back scaled by the gain, 0.7-0.8 a frame at this noise).
  std::vector<SmootherFrame> whole = c.frames;
  SmoothBackward({0, 1}, &whole);
  for (std::size_t k = 10; k + 5 < out.size(); ++k) {
    if (!out[k].has_estimate) continue;
    const double sd = std::sqrt(whole[k].estimate.covariance(0, 0));
    EXPECT_LT(std::abs(out[k].estimate.state[0] - whole[k].estimate.state[0]), 0.5 * sd);
  }
  // As long a lag as the log: the same as the whole log's pass.
  FixedLagSmoother all({0, 1}, 1000);
  std::vector<SmootherFrame> out_all;
  for (const SmootherFrame& f : c.frames)
    for (SmootherFrame& d : all.Push(f)) out_all.push_back(std::move(d));
  EXPECT_TRUE(out_all.empty());
  out_all = all.Flush();
  for (std::size_t k = 0; k < out_all.size(); ++k) {
    if (!out_all[k].has_estimate) continue;
    EXPECT_EQ(out_all[k].estimate.state, whole[k].estimate.state);
  }
}

TEST(Smoother, NamesTheStatesItSmoothsAndRefusesOthers) {
  EXPECT_TRUE(StatesToSmooth("none", {true, false}).empty());
  EXPECT_EQ(StatesToSmooth("wheels", {false, true, true}), (std::vector<int>{1, 2}));
  EXPECT_EQ(StatesToSmooth("all", {false, true}), (std::vector<int>{0, 1}));
  EXPECT_THROW(StatesToSmooth("axles", {true}), UsageError);
}

// End to end on a projected drive of the default rover: wheel_fl's correction markers are
// hidden for its first two turns. Filtered, its angle is unknown there (sd over 0.1 rad);
// smoothed, the flow carries the first marker's angle back to the first frame, on the same
// turn, within its sigma.
TEST(Smoother, AWheelsFirstMarkerPlacesTheFramesBeforeIt) {
  const io::RoverSetup setup =
      io::ReadRoverSetup(std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml");
  const kinematics::RoverModel& rover = setup.rover;
  const int fl = rover.StateIndex("wheel_fl"), link = rover.LinkIndex("wheel_fl");
  testing_projected::ProjectOptions po;
  po.sigma_px = 0.2;
  std::mt19937_64 rng(21);
  JointEstimator est(rover);
  FixedLagSmoother smoother({fl}, 1000);
  std::vector<StateEstimate> filtered;
  std::vector<SmootherFrame> smoothed;
  std::vector<double> prev;
  constexpr int kHidden = 66, kDrive = 100;  // 1.9 rad/s at 10 frames/s: 33 frames a turn
  for (int k = 0; k < kDrive; ++k) {
    const std::vector<double> x = testing_projected::StateAt(0.1 * k);
    measure::FrameMeasurements f = testing_projected::Project(
        rover, setup.camera, x, k > 0 ? &prev : nullptr, TimestampNs(k) * 100'000'000,
        TimestampNs(k - 1) * 100'000'000, po, rng);
    if (k < kHidden) {
      auto& ms = f.measurements;
      ms.erase(std::remove_if(ms.begin(), ms.end(),
                              [&](const measure::Measurement& m) {
                                return m.type == measure::MeasurementType::kCorrectionMarker &&
                                       m.link == link;
                              }),
               ms.end());
    }
    prev = x;
    SmootherFrame sf;
    sf.timestamp_ns = f.timestamp_ns;
    sf.estimate = est.Estimate(f);
    sf.has_estimate = sf.estimate.status.estimated;
    ASSERT_TRUE(sf.has_estimate) << "frame " << k;
    filtered.push_back(sf.estimate);
    for (SmootherFrame& d : smoother.Push(sf)) smoothed.push_back(std::move(d));
  }
  for (SmootherFrame& d : smoother.Flush()) smoothed.push_back(std::move(d));
  ASSERT_EQ(smoothed.size(), std::size_t(kDrive));
  auto error = [&](const StateEstimate& e, int k) {
    return e.state[fl] - testing_projected::StateAt(0.1 * k)[std::size_t(fl)];
  };
  // Where the angle became known, and on which turn.
  int first_known = -1;
  for (int k = 0; k < kDrive && first_known < 0; ++k)
    if (filtered[std::size_t(k)].covariance(fl, fl) < 0.01) first_known = k;
  ASSERT_GE(first_known, kHidden);
  const double turns =
      2 * kPi * std::round(error(filtered[std::size_t(first_known)], first_known) / (2 * kPi));
  int unknown_filtered = 0;
  // From the third frame on: the wheel's first flow (frame 1) is not checked against a known
  // speed, so frames 0 and 1 stay unknown (their angle moved back by the filter's steps).
  for (int k = 2; k < first_known; ++k) {
    const StateEstimate& e = smoothed[std::size_t(k)].estimate;
    unknown_filtered += filtered[std::size_t(k)].covariance(fl, fl) > 0.01;
    const double sd = std::sqrt(e.covariance(fl, fl));
    EXPECT_LT(sd, 0.05) << "frame " << k;
    EXPECT_LT(std::abs(error(e, k) - turns), std::max(3 * sd, 0.01)) << "frame " << k;
  }
  EXPECT_GE(unknown_filtered, kHidden - 4);
  EXPECT_GT(smoothed[0].estimate.covariance(fl, fl), 0.01);
  // The other states are the filter's.
  const int roll = rover.StateIndex("front_axle_roll");
  EXPECT_EQ(smoothed[10].estimate.state[roll], filtered[10].state[roll]);
}

}  // namespace
}  // namespace optikin::estimate
