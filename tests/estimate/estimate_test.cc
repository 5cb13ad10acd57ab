// The per-frame joint estimator and the sequential baseline on projected synthetic markers:
// every cost function through ceres::GradientChecker, exact data -> exact answers, noisy data
// inside the reported covariance (NEES over seeds), hidden markers flagged and carried, a
// diverged solve reported and recovered from.
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>

#include "estimate/gradient_check.h"
#include "estimate/projected.h"
#include "optikin/core/error.h"
#include "optikin/estimate/costs.h"
#include "optikin/estimate/joint_estimator.h"
#include "optikin/estimate/sequential_estimator.h"
#include "optikin/io/measurements_io.h"
#include "optikin/io/rover_io.h"
#include "optikin/io/states_io.h"

namespace optikin::estimate {
namespace {

using kinematics::Rigid3d;
using measure::MeasurementType;
using testing_projected::ExpectGradientsOk;
using testing_projected::Project;
using testing_projected::ProjectOptions;
using testing_projected::RunDrive;

const std::string kRover = std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml";

const io::RoverSetup& Rig() {
  static const io::RoverSetup s = io::ReadRoverSetup(kRover);
  return s;
}
const kinematics::RoverModel& Rover() { return Rig().rover; }
const camera::Camera& Cam() { return Rig().camera; }

using testing_projected::StateAt;  // the drive: every joint moving, wheels ~0.2 rad per frame
constexpr TimestampNs kPeriod = 100'000'000;  // 10 frames/s

// Observations of the model's points at `x` (bearings slightly off, so residuals are non-zero).
std::vector<PointObservation> LinkPoints(int link, const std::vector<double>& x, double robust) {
  std::vector<PointObservation> out;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0, 1);
  for (const auto& m : measure::ProjectModelPoints(Rover(), Cam(), x.data())) {
    if (m.link != link) continue;
    camera::BearingMeasurement obs;
    EXPECT_TRUE(camera::PixelToBearing(Cam(), m.pixel + Vec2d(g(rng), g(rng)),
                                       Mat2d(Eigen::Vector2d(0.3, 0.5).asDiagonal()), &obs));
    PointObservation o;
    EXPECT_TRUE(MakeSphereObservation(obs, robust, &o));
    o.p_in_link = m.p_in_link;
    out.push_back(o);
  }
  return out;
}

TEST(Costs, LinkBearingsGradients) {
  std::vector<double> x = StateAt(2.1);
  auto kin = std::make_shared<KinematicsCache>(Rover());
  for (const char* name : {"front_axle", "rear_steer_link", "wheel_fl"}) {
    const int l = Rover().LinkIndex(name);
    for (const double robust : {0.0, 1.0}) {
      SCOPED_TRACE(std::string(name) + " robust " + std::to_string(robust));
      std::vector<PointObservation> pts;
      pts = LinkPoints(l, x, robust);
      ASSERT_FALSE(pts.empty()) << name;
      LinkBearingsCost cost(std::make_shared<KinematicsCache>(Rover()), Rover().cam_from_mount, l,
                            pts);
      ExpectGradientsOk(cost, {x.data()});
    }
  }
}

// A frame's tag corners with the correlated noise of fitted edges (ends_corr -0.55, a common
// offset of 0.03 px), by link,
// with the measurements they came from.
struct TagCornersOfLinks {
  measure::FrameMeasurements frame;
  std::map<int, std::vector<PointObservation>> points;
  std::map<int, std::vector<const measure::Measurement*>> sources;
};
TagCornersOfLinks CorrelatedCorners(const std::vector<double>& x, double robust,
                                    std::uint64_t seed) {
  TagCornersOfLinks out;
  std::mt19937_64 rng(seed);
  ProjectOptions po;
  po.sigma_px = 0.3;
  po.tag_edge_ends_corr = -0.55;
  po.tag_edge_common_sigma_px = 0.03;
  po.correction = false;
  po.flow = false;
  out.frame = Project(Rover(), Cam(), x, nullptr, 0, 0, po, rng);
  for (const measure::Measurement& m : out.frame.measurements) {
    PointObservation o;
    EXPECT_TRUE(MakeSphereObservation(m.obs, robust, &o));
    o.p_in_link = m.p_in_link;
    out.points[m.link].push_back(o);
    out.sources[m.link].push_back(&m);
  }
  return out;
}

TEST(Costs, CorrelatedTagCornersGradients) {
  std::vector<double> x = StateAt(2.1);
  for (const double robust : {0.0, 1.0}) {
    TagCornersOfLinks c = CorrelatedCorners(x, robust, 5);
    for (const char* name : {"front_axle", "rear_axle"}) {  // the links with tags
      SCOPED_TRACE(std::string(name) + " robust " + std::to_string(robust));
      const int l = Rover().LinkIndex(name);
      std::vector<PointObservation> pts = c.points[l];
      std::vector<const measure::Measurement*> ms = c.sources[l];
      const std::vector<CorrelatedPoints> groups = GroupTagCorners(&ms, &pts);
      ASSERT_FALSE(groups.empty());
      LinkBearingsCost cost(std::make_shared<KinematicsCache>(Rover()), Rover().cam_from_mount, l,
                            pts, groups);
      ExpectGradientsOk(cost, {x.data()});
      // With the frame's polar bias as a second parameter block, on the tag corners (as the
      // estimator does; a colour marker's derivative would be exactly 0 in one row, where the
      // checker's relative error is meaningless).
      for (std::size_t i = 0; i < pts.size(); ++i)
        if (ms[i]->type == MeasurementType::kTagCorner)
          pts[i].polar_bias_tangent = PolarBiasDirection(pts[i].basis, ms[i]->obs.bearing);
      LinkBearingsCost biased(std::make_shared<KinematicsCache>(Rover()), Rover().cam_from_mount, l,
                              pts, groups, true);
      double beta = 3e-4;
      ExpectGradientsOk(biased, {x.data(), &beta});
    }
  }
}

// A bearing turned a small angle away from the optical axis moves along PolarBiasDirection.
TEST(Costs, PolarBiasDirectionIsTheMoveAwayFromTheAxis) {
  for (const Vec3d& v : {Vec3d(0.3, -0.2, 0.9), Vec3d(-0.5, 0.6, 0.1), Vec3d(0.2, 0.7, -0.4)}) {
    const Vec3d b = v.normalized();
    const Mat32d B = camera::TangentBasis(b);
    const double theta = std::acos(b.z()), phi = std::atan2(b.y(), b.x()), beta = 1e-6;
    const Vec3d moved(std::sin(theta + beta) * std::cos(phi),
                      std::sin(theta + beta) * std::sin(phi), std::cos(theta + beta));
    const Vec2d d = PolarBiasDirection(B, b);
    EXPECT_NEAR(d.norm(), 1.0, 1e-12);
    const Vec2d e = camera::TangentError(B, moved);
    EXPECT_NEAR((e - beta * d).norm(), 0.0, 1e-11) << v.transpose();
  }
  EXPECT_EQ(PolarBiasDirection(camera::TangentBasis(Vec3d::UnitZ()), Vec3d::UnitZ()),
            Vec2d::Zero());
}

// Whitened as one block, a tag's residuals are its eight tangent errors weighed by the inverse
// of their joint covariance; markers that are not tag corners stay as they were.
TEST(Costs, ATagsCornersAreWhitenedAsOneBlock) {
  const std::vector<double> x = StateAt(1.7);
  TagCornersOfLinks c = CorrelatedCorners(x, 0.0, 9);
  const int l = Rover().LinkIndex("front_axle");
  std::vector<PointObservation> pts = c.points[l];
  std::vector<const measure::Measurement*> ms = c.sources[l];
  const std::size_t n = pts.size();
  const std::vector<CorrelatedPoints> groups = GroupTagCorners(&ms, &pts);
  ASSERT_EQ(ms.size(), n);
  ASSERT_EQ(pts.size(), n);
  int colour = 0;
  for (const measure::Measurement* m : ms) colour += m->type == MeasurementType::kColourMarker;
  ASSERT_GT(colour, 0);
  ASSERT_EQ(groups.size(), std::size_t(n - std::size_t(colour)) / 4);  // whole tags, 4 corners
  LinkBearingsCost cost(std::make_shared<KinematicsCache>(Rover()), Rover().cam_from_mount, l, pts,
                        groups);
  std::vector<double> r(2 * n);
  const double* params[] = {x.data()};
  ASSERT_TRUE(cost.Evaluate(params, r.data(), nullptr));
  std::vector<Rigid3d> poses;
  kinematics::ForwardKinematics(Rover(), x.data(), &poses);
  for (const CorrelatedPoints& g : groups) {
    ASSERT_EQ(g.count, 4);
    Eigen::Matrix<double, 8, 8> C = Eigen::Matrix<double, 8, 8>::Zero();
    Eigen::Matrix<double, 8, 1> e;
    double chi2 = 0;
    for (int a = 0; a < 4; ++a) {
      const measure::Measurement& m = *ms[std::size_t(g.first + a)];
      EXPECT_EQ(m.id.back(), char('0' + a)) << "corners in order";
      const int b = (a + 1) % 4, c2 = (a + 2) % 4;
      C.block<2, 2>(2 * a, 2 * a) = m.obs.cov_tangent;
      C.block<2, 2>(2 * a, 2 * b) = m.cov_tangent_next;
      C.block<2, 2>(2 * b, 2 * a) = m.cov_tangent_next.transpose();
      C.block<2, 2>(2 * a, 2 * c2) = m.cov_tangent_opposite;
      const Vec3d p = Rover().cam_from_mount * (poses[std::size_t(l)] * m.p_in_link);
      e.segment<2>(2 * a) = camera::TangentError(m.obs.tangent_basis, p);
      chi2 += r[std::size_t(2 * (g.first + a))] * r[std::size_t(2 * (g.first + a))] +
              r[std::size_t(2 * (g.first + a) + 1)] * r[std::size_t(2 * (g.first + a) + 1)];
    }
    EXPECT_NEAR(chi2, e.dot(C.ldlt().solve(e)), 1e-9 * chi2);
    // The independent reading differs: the correlations carry weight.
    double chi2_iid = 0;
    for (int a = 0; a < 4; ++a)
      chi2_iid += e.segment<2>(2 * a).dot(
          C.block<2, 2>(2 * a, 2 * a).ldlt().solve(Vec2d(e.segment<2>(2 * a))));
    EXPECT_GT(std::abs(chi2 - chi2_iid), 1e-3 * chi2);
  }
  // Colour markers come first and keep their own whitening.
  for (int i = 0; i < colour; ++i) {
    const measure::Measurement& m = *ms[std::size_t(i)];
    EXPECT_EQ(m.type, MeasurementType::kColourMarker);
    const Vec3d p = Rover().cam_from_mount * (poses[std::size_t(l)] * m.p_in_link);
    const Vec2d e = camera::TangentError(m.obs.tangent_basis, p);
    const Vec2d w = pts[std::size_t(i)].sqrt_info * e;
    EXPECT_NEAR(r[std::size_t(2 * i)], w[0], 1e-12);
    EXPECT_NEAR(r[std::size_t(2 * i + 1)], w[1], 1e-12);
  }
  // A tag whose cross-covariances make its covariance indefinite keeps its corners apart.
  std::vector<measure::Measurement> bad;
  for (const measure::Measurement* m : c.sources[l]) bad.push_back(*m);
  for (measure::Measurement& m : bad) m.cov_tangent_opposite = 5 * m.obs.cov_tangent;
  std::vector<const measure::Measurement*> bad_ms;
  for (const measure::Measurement& m : bad) bad_ms.push_back(&m);
  std::vector<PointObservation> bad_pts = c.points[l];
  EXPECT_TRUE(GroupTagCorners(&bad_ms, &bad_pts).empty());
}

TEST(Costs, WheelFlowGradients) {
  std::vector<double> x = StateAt(2.1), xp = StateAt(2.0);
  std::mt19937_64 rng(3);
  ProjectOptions po;
  po.flow_sigma_px = 0.5;
  const auto f = Project(Rover(), Cam(), x, &xp, 1, 0, po, rng);
  for (const char* wheel : {"wheel_fl", "wheel_rr"}) {
    const int l = Rover().LinkIndex(wheel), j = Rover().JointIndex(wheel);
    for (const double robust : {0.0, 2.0}) {
      SCOPED_TRACE(std::string(wheel) + " robust " + std::to_string(robust));
      std::vector<FlowObservation> tracks;
      for (const auto& m : f.measurements) {
        if (m.type != MeasurementType::kFlow || m.link != l) continue;
        FlowObservation o;
        ASSERT_TRUE(MakeSphereObservation(m.obs, robust, &o));
        o.bearing_prev = m.bearing_prev;
        o.radius = Rover().links[std::size_t(l)].wheel->radius;
        tracks.push_back(o);
      }
      ASSERT_GE(tracks.size(), 10u);
      WheelFlowCost cost(std::make_shared<KinematicsCache>(Rover()),
                         std::make_shared<KinematicsCache>(Rover()), Rover().cam_from_mount, j,
                         tracks);
      ExpectGradientsOk(cost, {x.data(), xp.data()});
    }
  }
}

TEST(Costs, PriorAndProcessGradients) {
  const int n = 4;
  Eigen::VectorXd mean(n), delta(n), sigma(n);
  mean << 0.1, -0.2, 0.3, 1.0;
  delta << 0.01, 0.02, -0.03, 0.2;
  sigma << 0.1, 0.2, 0.05, 1.0;
  Eigen::MatrixXd L = Eigen::MatrixXd::Random(n, n);
  L = L.triangularView<Eigen::Upper>();
  L.diagonal().array() += 3;
  std::vector<double> a = {0.3, 0.1, -0.4, 2.0}, b = {0.2, 0.0, -0.2, 1.5};
  GaussianPriorCost prior(mean, L);
  ExpectGradientsOk(prior, {a.data()});
  ProcessCost process(delta, sigma);
  ExpectGradientsOk(process, {a.data(), b.data()});
}

TEST(Costs, RobustifiedResidualGradients) {
  // A small cost with the in-block Cauchy loss, through the GradientChecker.
  struct Cost : ceres::CostFunction {
    Cost() {
      set_num_residuals(2);
      mutable_parameter_block_sizes()->push_back(2);
    }
    bool Evaluate(double const* const* x, double* r, double** J) const override {
      const double t = x[0][0], u = x[0][1];
      r[0] = 5 * std::sin(t) + 1 + u;
      r[1] = -3 * t * t + u * u;
      double* j = J ? J[0] : nullptr;
      if (j) {
        j[0] = 5 * std::cos(t);
        j[1] = 1;
        j[2] = -6 * t;
        j[3] = 2 * u;
      }
      RobustifyInPlace(1.0, r, j, 2);
      return true;
    }
  } cost;
  for (const double t : {0.0, 0.3, 1.0}) {
    std::vector<double> x = {t, 0.7};
    ExpectGradientsOk(cost, {x.data()});
  }
}

TEST(Costs, RobustResidualIsTheCauchyCost) {
  for (const double s : {0.01, 1.0, 25.0, 1e4}) {
    double r[2] = {std::sqrt(s) * 0.6, std::sqrt(s) * 0.8};
    RobustifyInPlace(2.0, r, nullptr, 0);
    EXPECT_NEAR(r[0] * r[0] + r[1] * r[1], 4.0 * std::log1p(s / 4.0), 1e-12 * (1 + s));
  }
}

TEST(Costs, RayCylinderFindsTheNearSide) {
  // A camera 0.5 m above a wheel (cylinder about x, radius 0.1) looking straight down.
  Rigid3d cam_from_wheel;
  cam_from_wheel.R = kinematics::RotationAboutAxis(Vec3d::UnitX(), kPi);
  cam_from_wheel.t = Vec3d(0, 0, 0.5);
  Vec3d p;
  bool grazing = true;
  ASSERT_TRUE(RayCylinder(cam_from_wheel, Vec3d::UnitZ(), 0.1, &p, &grazing));
  EXPECT_FALSE(grazing);
  EXPECT_NEAR(p[2], 0.1, 1e-12);  // the top of the wheel
  EXPECT_NEAR(p[1], 0.0, 1e-12);
  ASSERT_TRUE(RayCylinder(cam_from_wheel, Vec3d(0, 0.5, 1).normalized(), 0.1, &p, &grazing));
  EXPECT_TRUE(grazing);  // passes beside the wheel: the nearest point, on the cylinder
  EXPECT_NEAR(std::hypot(p[1], p[2]), 0.1, 1e-12);
  EXPECT_FALSE(RayCylinder(cam_from_wheel, -Vec3d::UnitZ(), 0.1, &p));  // points away
}

// The error of frame k's estimate against the drive's truth.
Eigen::VectorXd DriveError(const StateEstimate& e, int k) {
  const std::vector<double> x = StateAt(0.1 * k);
  Eigen::VectorXd err(e.state.size());
  for (int s = 0; s < int(err.size()); ++s) err[s] = e.state[s] - x[std::size_t(s)];
  return err;
}

// Exact bearings everywhere (the covariances stay those of 0.01 px).
ProjectOptions Exact() {
  ProjectOptions po;
  po.sigma_px = 0;
  po.correction_sigma_px = 0;
  po.flow_sigma_px = 0;
  return po;
}

TEST(JointEstimator, ExactMeasurementsGiveTheExactState) {
  JointEstimator est(Rover());
  const auto estimates = RunDrive(est, 6, Exact(), 1);
  for (std::size_t k = 0; k < estimates.size(); ++k) {
    const StateEstimate& e = estimates[k];
    ASSERT_TRUE(e.status.estimated) << e.status.message;
    EXPECT_TRUE(e.status.covariance_ok);
    const std::vector<double> x = StateAt(0.1 * double(k));
    for (int s = 0; s < Rover().num_states(); ++s) {
      EXPECT_TRUE(e.observed[std::size_t(s)]) << k << " " << Rover().state_names[std::size_t(s)];
      EXPECT_NEAR(e.state[s], x[std::size_t(s)], 1e-6)
          << "frame " << k << " " << Rover().state_names[std::size_t(s)];
      EXPECT_GT(e.covariance(s, s), 0);
    }
  }
  EXPECT_TRUE(estimates[0].status.initialised);
  EXPECT_FALSE(estimates[1].status.initialised);
  EXPECT_GE(estimates[1].status.used[3], 60);  // flow tracks used (at most 20 per wheel)
}

TEST(JointEstimator, AJointPulledPastItsLimitStopsAtTheLimit) {
  // The estimator's rover allows front_steer 0.02 rad less than the drive reaches: the solve
  // without bounds lands outside, and the bounded solve puts it on the limit.
  kinematics::RoverModel rover = Rover();
  const int s = rover.StateIndex("front_steer");
  double lowest = INFINITY;
  for (int k = 0; k < 6; ++k) lowest = std::min(lowest, StateAt(0.1 * k)[std::size_t(s)]);
  kinematics::Joint& joint = rover.joints[std::size_t(rover.JointIndex("front_steer"))];
  joint.upper = joint.zero_offset + lowest - 0.02;
  JointEstimator est(rover);
  const auto estimates = RunDrive(est, 6, Exact(), 1);
  for (std::size_t k = 0; k < estimates.size(); ++k) {
    const StateEstimate& e = estimates[k];
    ASSERT_TRUE(e.status.estimated) << k << " " << e.status.message;
    EXPECT_TRUE(e.status.at_limit) << k;
    EXPECT_LE(e.state[s], lowest - 0.02 + 1e-12) << k;
    EXPECT_NEAR(e.state[s], lowest - 0.02, 1e-6) << k;
  }
  // Within the limits nothing is at a limit.
  JointEstimator free_est(Rover());
  for (const StateEstimate& e : RunDrive(free_est, 6, Exact(), 1)) EXPECT_FALSE(e.status.at_limit);
}

TEST(SequentialEstimator, ExactMeasurementsGiveTheExactState) {
  SequentialEstimator est(Rover());
  const auto estimates = RunDrive(est, 6, Exact(), 1);
  for (std::size_t k = 0; k < estimates.size(); ++k) {
    const std::vector<double> x = StateAt(0.1 * double(k));
    for (int s = 0; s < Rover().num_states(); ++s)
      EXPECT_NEAR(estimates[k].state[s], x[std::size_t(s)], 1e-6)
          << "frame " << k << " " << Rover().state_names[std::size_t(s)];
  }
}

TEST(SequentialEstimator, WheelAngleFollowsTheFlowBetweenCorrectionMarkers) {
  SequentialEstimator est(Rover());
  ProjectOptions po;
  po.flow_sigma_px = 0;
  po.correction_sigma_px = 0;
  const int wl = Rover().LinkIndex("wheel_fl"), s = Rover().StateIndex("wheel_fl");
  // Correction markers only in the first frame: afterwards the angle is the flow's integral.
  const auto estimates = RunDrive(est, 8, po, 2, [&](int k, measure::FrameMeasurements* f) {
    if (k == 0) return;
    auto& ms = f->measurements;
    ms.erase(
        std::remove_if(ms.begin(), ms.end(),
                       [](const auto& m) { return m.type == MeasurementType::kCorrectionMarker; }),
        ms.end());
  });
  (void)wl;
  for (std::size_t k = 0; k < estimates.size(); ++k)
    EXPECT_NEAR(estimates[k].state[s], StateAt(0.1 * double(k))[std::size_t(s)], 2e-3) << k;
  // Variance grows with every frame of flow, by at least the floor of one frame's rotation
  // (exact tracks agree perfectly; their shared errors would not).
  const double floor = SequentialOptions().flow_step_sigma_floor;
  EXPECT_GE(estimates[7].covariance(s, s) - estimates[2].covariance(s, s), 5 * floor * floor);
}

// The poster's drift reset reads the wheel angle from the marker's bearing on the wheel's
// cylinder at this frame's axle and steering, not from the measurement's `wheel_angle` (which the
// measurer reads in its predicted pose), and reports the variance the bearing's carries.
TEST(SequentialEstimator, ACorrectionMarkerResetsTheWheelFromItsBearing) {
  const auto wheel_states = [] {
    std::vector<int> out;
    for (const char* name : {"wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"})
      out.push_back(Rover().StateIndex(name));
    return out;
  }();
  {
    SequentialEstimator est(Rover());
    const auto estimates = RunDrive(est, 1, Exact(), 1, [](int, measure::FrameMeasurements* f) {
      for (auto& m : f->measurements)
        if (m.type == MeasurementType::kCorrectionMarker) m.wheel_angle += 0.05;
    });
    const std::vector<double> x = StateAt(0);
    for (const int s : wheel_states) {
      EXPECT_TRUE(estimates[0].observed[std::size_t(s)]) << Rover().state_names[std::size_t(s)];
      EXPECT_NEAR(estimates[0].state[s], x[std::size_t(s)], 1e-6)
          << Rover().state_names[std::size_t(s)];
    }
  }
  ProjectOptions po = Exact();
  po.correction_sigma_px = 0.5;
  double nees = 0;
  int n = 0;
  for (int seed = 0; seed < 300; ++seed) {
    SequentialEstimator est(Rover());
    const StateEstimate e = RunDrive(est, 1, po, 500 + std::uint64_t(seed))[0];
    const Eigen::VectorXd err = DriveError(e, 0);
    for (const int s : wheel_states) {
      if (!e.observed[std::size_t(s)]) continue;
      nees += err[s] * err[s] / e.covariance(s, s);
      ++n;
    }
  }
  ASSERT_GE(n, 600);
  std::printf("sequential wheel resets: NEES/dof %.3f over %d\n", nees / n, n);
  // Mean of n chi-square(1) values: 1 with a standard deviation of sqrt(2 / n) (< 0.06).
  EXPECT_NEAR(nees / n, 1.0, 0.2) << n << " wheel resets";
}

TEST(SequentialEstimator, RefusesARoverItCannotPlace) {
  kinematics::RoverModel r = Rover();
  for (auto& l : r.links)
    if (l.name == "front_steer_link") l.colour_markers.clear();
  EXPECT_THROW(
      {
        try {
          SequentialEstimator est(r);
        } catch (const UnsupportedError& e) {
          EXPECT_NE(std::string(e.what()).find("front_steer"), std::string::npos) << e.what();
          throw;
        }
      },
      UnsupportedError);
}

// Normalised estimation error squared of every joint over seeds and frames: its mean must lie
// within the chi-square bounds for the number of samples.
TEST(JointEstimator, NoisyMeasurementsLandInsideTheReportedCovariance) {
  const int seeds = 12, frames = 25, n = Rover().num_states();
  ProjectOptions po;
  po.sigma_px = 0.3;
  po.correction_sigma_px = 0.5;
  po.flow_sigma_px = 0.3;
  double nees_sum = 0;
  int samples = 0;
  std::vector<int> within_2sigma(std::size_t(n), 0);
  for (int seed = 0; seed < seeds; ++seed) {
    JointEstimator est(Rover());
    const auto estimates = RunDrive(est, frames, po, 100 + std::uint64_t(seed));
    for (int k = 0; k < frames; ++k) {
      const StateEstimate& e = estimates[std::size_t(k)];
      ASSERT_TRUE(e.status.estimated);
      const Eigen::VectorXd err = DriveError(e, k);
      nees_sum += err.dot(e.covariance.ldlt().solve(err));
      ++samples;
      for (int s = 0; s < n; ++s)
        if (std::abs(err[s]) <= 2 * e.sigma(s)) ++within_2sigma[std::size_t(s)];
    }
  }
  // Frames of one run are correlated (the wheel angles integrate), so the bound is taken on the
  // seeds alone: mean NEES per dof within 1 +- 3 sqrt(2 / (n * seeds)).
  const double per_dof = nees_sum / samples / n;
  const double tol = 3 * std::sqrt(2.0 / (n * seeds));
  EXPECT_NEAR(per_dof, 1.0, tol) << "NEES per dof";
  for (int s = 0; s < n; ++s) {
    const double frac = double(within_2sigma[std::size_t(s)]) / samples;
    EXPECT_GT(frac, 0.85) << Rover().state_names[std::size_t(s)];
  }
}

// Tag corners whose errors are correlated along shared edges, as fitted corners' are: with the
// cross-covariances whitened the estimate lands inside its covariance; read as independent
// corners, the same data give a covariance far too wide.
TEST(JointEstimator, CorrelatedTagCornersLandInsideTheReportedCovariance) {
  const int seeds = 10, frames = 12, n = Rover().num_states();
  ProjectOptions po;
  po.sigma_px = 0.3;
  po.tag_edge_ends_corr = -0.55;
  po.tag_edge_common_sigma_px = 0.03;
  po.correction_sigma_px = 0.5;
  po.flow_sigma_px = 0.3;
  const std::vector<int> axle = {
      Rover().StateIndex("front_axle_roll"), Rover().StateIndex("rear_axle_roll"),
      Rover().StateIndex("front_axle_height"), Rover().StateIndex("rear_axle_height")};
  for (const int s : axle) ASSERT_GE(s, 0);
  for (const bool drop_cross : {false, true}) {
    SCOPED_TRACE(drop_cross ? "read as independent" : "whitened together");
    double nees = 0, nees_axle = 0;
    int samples = 0;
    for (int seed = 0; seed < seeds; ++seed) {
      JointEstimator est(Rover());
      const auto estimates = RunDrive(est, frames, po, 300 + std::uint64_t(seed),
                                      [&](int, measure::FrameMeasurements* f) {
                                        if (drop_cross)
                                          for (measure::Measurement& m : f->measurements) {
                                            m.cov_tangent_next.setZero();
                                            m.cov_tangent_opposite.setZero();
                                          }
                                      });
      for (int k = 0; k < frames; ++k) {
        const StateEstimate& e = estimates[std::size_t(k)];
        ASSERT_TRUE(e.status.estimated);
        const Eigen::VectorXd err = DriveError(e, k);
        nees += err.dot(e.covariance.ldlt().solve(err)) / n;
        for (const int s : axle) nees_axle += err[s] * err[s] / e.covariance(s, s) / 4;
        ++samples;
      }
    }
    nees /= samples;
    nees_axle /= samples;
    const double tol = 3 * std::sqrt(2.0 / (n * seeds));
    std::printf("%s: NEES/dof %.2f, axle joints %.2f\n",
                drop_cross ? "read as independent" : "whitened together", nees, nees_axle);
    if (!drop_cross) {
      EXPECT_NEAR(nees, 1.0, tol) << "NEES per dof";
      EXPECT_NEAR(nees_axle, 1.0, 3 * std::sqrt(2.0 / (4 * seeds))) << "axle NEES per dof";
    } else {
      EXPECT_LT(nees_axle, 0.75) << "axle NEES per dof of the independent reading";
    }
  }
}

// Every tag corner of a frame seen a common angle further from the optical axis (as rendered
// tags are, by 0.005 px): solved for as the frame's polar bias, the axle heights it moves land
// inside their covariance; without it they do not.
TEST(JointEstimator, AFramesPolarBiasIsMarginalisedIntoTheHeights) {
  const int seeds = 8, frames = 12;
  const double sigma_bias = 1e-3;  // [rad], ~0.3 px: as large as the corners' own noise
  const std::vector<int> heights = {Rover().StateIndex("front_axle_height"),
                                    Rover().StateIndex("rear_axle_height")};
  for (const int s : heights) ASSERT_GE(s, 0);
  for (const double assumed : {sigma_bias, 0.0}) {
    SCOPED_TRACE("polar bias sigma " + std::to_string(assumed));
    JointOptions jo;
    jo.tag_polar_bias_sigma = assumed;
    double nees = 0;
    int samples = 0;
    for (int seed = 0; seed < seeds; ++seed) {
      JointEstimator est(Rover(), jo);
      std::mt19937_64 rng(500 + std::uint64_t(seed));
      std::normal_distribution<double> g(0, 1);
      std::vector<double> prev;
      for (int k = 0; k < frames; ++k) {
        ProjectOptions po;
        po.sigma_px = 0.3;
        po.tag_edge_ends_corr = -0.55;
        po.tag_polar_bias = sigma_bias * g(rng);
        const std::vector<double> x = StateAt(0.1 * k);
        const auto f = Project(Rover(), Cam(), x, k > 0 ? &prev : nullptr, k * kPeriod,
                               (k - 1) * kPeriod, po, rng);
        prev = x;
        const StateEstimate e = est.Estimate(f);
        ASSERT_TRUE(e.status.estimated);
        for (const int s : heights) {
          const double err = e.state[s] - x[std::size_t(s)];
          nees += err * err / e.covariance(s, s) / 2;
        }
        ++samples;
      }
    }
    nees /= samples;
    std::printf("polar bias sigma %.0e assumed: axle heights NEES/dof %.2f\n", assumed, nees);
    if (assumed > 0)
      EXPECT_NEAR(nees, 1.0, 3 * std::sqrt(2.0 / (2 * seeds)));
    else
      EXPECT_GT(nees, 2.0);
  }
}

TEST(JointEstimator, HiddenMarkersAreFlaggedAndCarried) {
  JointEstimator est(Rover());
  ProjectOptions po;
  po.sigma_px = 0.2;
  const int steer = Rover().StateIndex("front_steer");
  const int link = Rover().LinkIndex("front_steer_link"), fl = Rover().LinkIndex("wheel_fl"),
            fr = Rover().LinkIndex("wheel_fr");
  // The steering linkage's markers vanish in frames 10..14, and with them everything on the
  // front wheels (which turn with the steering and so would observe it).
  const auto estimates = RunDrive(est, 20, po, 5, [&](int k, measure::FrameMeasurements* f) {
    if (k < 10 || k >= 15) return;
    auto& ms = f->measurements;
    ms.erase(std::remove_if(
                 ms.begin(), ms.end(),
                 [&](const auto& m) { return m.link == link || m.link == fl || m.link == fr; }),
             ms.end());
  });
  for (int k = 0; k < 20; ++k) {
    const StateEstimate& e = estimates[std::size_t(k)];
    ASSERT_TRUE(e.status.estimated) << k;
    const bool hidden = k >= 10 && k < 15;
    EXPECT_EQ(e.observed[std::size_t(steer)], !hidden) << "frame " << k;
    EXPECT_EQ(e.observed[std::size_t(Rover().StateIndex("wheel_fl"))], !hidden) << "frame " << k;
    EXPECT_TRUE(e.observed[std::size_t(Rover().StateIndex("front_axle_roll"))]) << k;
    if (hidden) {
      EXPECT_GT(e.covariance(steer, steer), estimates[std::size_t(k - 1)].covariance(steer, steer))
          << "variance grows while carried, frame " << k;
      // Carried by the constant-velocity prediction: close to the truth, and within its sigma.
      const double err = e.state[steer] - StateAt(0.1 * k)[std::size_t(steer)];
      EXPECT_LT(std::abs(err), 3 * e.sigma(steer) + 1e-3) << k;
    }
  }
  EXPECT_LT(estimates[15].covariance(steer, steer), estimates[14].covariance(steer, steer) / 10);
}

TEST(JointEstimator, ACarriedWheelFollowsTheRoversAcceleration) {
  // The rover speeds up (every wheel at 2 rad/s^2); wheel fl loses all its measurements in
  // frames 10..15 and is carried. Its speed is scaled with the other wheels', one frame behind,
  // so its drift from where it was last seen grows by a dt^2 = 0.02 rad a frame (its absolute
  // angle may be unknown: no correction marker need have been seen); at its last own speed the
  // drift would grow quadratically, to 0.42 rad by frame 15.
  auto state_at = [](double t) {
    std::vector<double> x = StateAt(t);
    for (int s = 6; s < 10; ++s) x[std::size_t(s)] = 0.1 * s + 1.0 * t + 1.0 * t * t;
    return x;
  };
  JointEstimator est(Rover());
  ProjectOptions po;
  po.sigma_px = 0.2;
  std::mt19937_64 rng(31);
  const int fl = Rover().LinkIndex("wheel_fl"), s = Rover().StateIndex("wheel_fl");
  std::vector<double> prev;
  double offset = 0;  // the error when the wheel was last seen
  for (int k = 0; k < 16; ++k) {
    const std::vector<double> x = state_at(0.1 * k);
    auto f = Project(Rover(), Cam(), x, k > 0 ? &prev : nullptr, k * kPeriod, (k - 1) * kPeriod, po,
                     rng);
    if (k >= 10) {
      auto& ms = f.measurements;
      ms.erase(std::remove_if(ms.begin(), ms.end(), [&](const auto& m) { return m.link == fl; }),
               ms.end());
    }
    const StateEstimate e = est.Estimate(f);
    ASSERT_TRUE(e.status.estimated) << k;
    const double err = e.state[s] - x[std::size_t(s)];
    if (k == 9) offset = err;
    if (k >= 10) {
      EXPECT_FALSE(e.observed[std::size_t(s)]) << k;
      EXPECT_LT(std::abs(err - offset), 0.02 + 0.025 * (k - 9)) << "frame " << k;
    }
    prev = x;
  }
}

TEST(JointEstimator, ADivergedSolveIsReportedAndTheNextFrameRecovers) {
  JointEstimator est(Rover());
  ProjectOptions po;
  po.sigma_px = 0.2;
  const auto estimates = RunDrive(est, 8, po, 9, [&](int k, measure::FrameMeasurements* f) {
    if (k == 4) {
      // Garbage: every tag corner's bearing turned half a radian, a NaN bearing besides.
      for (auto& m : f->measurements)
        if (m.type == MeasurementType::kTagCorner) {
          m.obs.bearing = (kinematics::RotationAboutAxis(Vec3d::UnitX(), 0.5) * m.obs.bearing);
          m.obs.tangent_basis = camera::TangentBasis(m.obs.bearing);
        }
      measure::Measurement nan = f->measurements.front();
      nan.obs.bearing = Vec3d(std::nan(""), 0, 1);
      f->measurements.push_back(nan);
    }
  });
  EXPECT_FALSE(estimates[4].status.estimated);
  EXPECT_NE(estimates[4].status.message.find("diverged"), std::string::npos)
      << estimates[4].status.message;
  ASSERT_TRUE(estimates[5].status.estimated) << estimates[5].status.message;
  EXPECT_TRUE(estimates[5].status.initialised);
  const std::vector<double> x = StateAt(0.5);
  for (int s = 0; s < 6; ++s) {
    EXPECT_TRUE(estimates[5].observed[std::size_t(s)]) << s;
    EXPECT_LT(std::abs(estimates[5].state[s] - x[std::size_t(s)]), 4 * estimates[5].sigma(s)) << s;
  }
  // Wheels carried across the failure, then on track again.
  for (int s = 6; s < 10; ++s)
    EXPECT_NEAR(estimates[7].state[s], StateAt(0.7)[std::size_t(s)], 0.02);
}

TEST(JointEstimator, NoMeasurementsCarriesEveryJoint) {
  JointEstimator est(Rover());
  ProjectOptions po;
  po.sigma_px = 0.2;
  const auto estimates = RunDrive(est, 6, po, 4, [&](int k, measure::FrameMeasurements* f) {
    if (k == 5) f->measurements.clear();
  });
  const StateEstimate& e = estimates[5];
  ASSERT_TRUE(e.status.estimated);
  for (int s = 0; s < Rover().num_states(); ++s) {
    EXPECT_FALSE(e.observed[std::size_t(s)]) << s;
    EXPECT_GT(e.covariance(s, s), estimates[4].covariance(s, s)) << s;
  }
}

TEST(JointEstimator, OneMarkerOfEachPairHiddenInAThirdOfTheFrames) {
  // Shadows: in a random 30% of frames one colour marker of each pair (and, on the axles, the
  // tag beside it) is gone. Every frame must still get an estimate, every joint observed.
  JointEstimator est(Rover());
  ProjectOptions po;
  po.sigma_px = 0.2;
  std::mt19937_64 coin(11);
  std::uniform_real_distribution<double> u(0, 1);
  int hidden_frames = 0;
  const auto estimates = RunDrive(est, 60, po, 12, [&](int, measure::FrameMeasurements* f) {
    if (u(coin) >= 0.3) return;
    ++hidden_frames;
    auto& ms = f->measurements;
    ms.erase(std::remove_if(ms.begin(), ms.end(),
                            [](const auto& m) {
                              return m.id.find("_left") != std::string::npos ||
                                     m.id.rfind("0:", 0) == 0 || m.id.rfind("2:", 0) == 0;
                            }),
             ms.end());
  });
  EXPECT_GT(hidden_frames, 10);
  for (int k = 0; k < 60; ++k) {
    const StateEstimate& e = estimates[std::size_t(k)];
    ASSERT_TRUE(e.status.estimated) << k;
    const std::vector<double> x = StateAt(0.1 * k);
    for (int s = 0; s < 6; ++s) {
      EXPECT_TRUE(e.observed[std::size_t(s)]) << k << " " << s;
      EXPECT_LT(std::abs(e.state[s] - x[std::size_t(s)]), 4 * e.sigma(s) + 1e-5) << k << " " << s;
    }
  }
}

TEST(JointEstimator, CovarianceAgreesWithCeresCovariance) {
  JointOptions with_ceres;
  with_ceres.covariance_with_ceres = true;
  JointEstimator a(Rover()), b(Rover(), with_ceres);
  ProjectOptions po;
  po.sigma_px = 0.2;
  const auto ea = RunDrive(a, 5, po, 21), eb = RunDrive(b, 5, po, 21);
  for (int k = 0; k < 5; ++k) {
    ASSERT_TRUE(ea[std::size_t(k)].status.covariance_ok && eb[std::size_t(k)].status.covariance_ok);
    const Eigen::MatrixXd& A = ea[std::size_t(k)].covariance;
    const Eigen::MatrixXd& B = eb[std::size_t(k)].covariance;
    for (int i = 0; i < A.rows(); ++i)
      for (int j = 0; j < A.cols(); ++j)
        EXPECT_NEAR(A(i, j), B(i, j), 1e-6 * std::sqrt(B(i, i) * B(j, j))) << k << " " << i << j;
  }
}

TEST(StatesIo, WritesAndReadsBackAndNamesABadCell) {
  const std::string dir = ::testing::TempDir() + "/optikin_states_io";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::vector<std::string> joints = {"a", "b"};
  {
    io::StatesWriter w(dir + "/states.csv", dir + "/cov.jsonl", joints);
    StateEstimate e;
    e.state = Eigen::Vector2d(0.5, -1.25);
    e.covariance = Eigen::Vector2d(0.01, 0.04).asDiagonal();
    e.observed = {true, false};
    e.status.estimated = true;
    w.Append(10, &e);
    w.Append(20, nullptr, "no_measurements", "no line, for this frame");
    EXPECT_FALSE(std::ifstream(dir + "/states.csv").good());  // only the .partial until Close
    w.Close();
  }
  const io::StatesTable t = io::ReadStates(dir + "/states.csv");
  ASSERT_EQ(t.timestamps_ns.size(), 2u);
  EXPECT_EQ(t.joints, joints);
  EXPECT_DOUBLE_EQ(t.values[0][1], -1.25);
  EXPECT_DOUBLE_EQ(t.sigmas[0][1], 0.2);
  EXPECT_TRUE(std::isnan(t.values[1][0]));
  EXPECT_EQ(t.status[1], "no_measurements");
  {
    std::ofstream bad(dir + "/bad.csv");
    bad << "#timestamp [ns],a,a_sigma,status\n10,zero,0.1,ok\n";
  }
  try {
    io::ReadStates(dir + "/bad.csv");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("line 2: a: expected a finite number"), std::string::npos)
        << e.what();
  }
}

TEST(BindToModel, AMeasurementsFileRoundTripsToTheModelPoints) {
  std::mt19937_64 rng(1);
  const std::vector<double> x = StateAt(0.4), xp = StateAt(0.3);
  const auto f = Project(Rover(), Cam(), x, &xp, 2, 1, ProjectOptions(), rng);
  const std::string path = ::testing::TempDir() + "/bind.jsonl";
  {
    io::MeasurementsWriter w(path);
    w.Append(f);
    w.Close();
  }
  auto read = io::ReadMeasurements(path);
  ASSERT_EQ(read.size(), 1u);
  EXPECT_EQ(read[0].prev_timestamp_ns, 1);
  read[0].measurements.push_back(read[0].measurements.front());
  read[0].measurements.back().link_name = "no_such_link";
  EXPECT_EQ(measure::BindToModel(Rover(), &read[0]), 1);
  ASSERT_EQ(read[0].measurements.size(), f.measurements.size());
  for (std::size_t i = 0; i < f.measurements.size(); ++i) {
    EXPECT_EQ(read[0].measurements[i].link, f.measurements[i].link);
    if (f.measurements[i].type != MeasurementType::kFlow) {
      EXPECT_LT((read[0].measurements[i].p_in_link - f.measurements[i].p_in_link).norm(), 1e-12)
          << f.measurements[i].id;
    }
  }
}

}  // namespace
}  // namespace optikin::estimate
