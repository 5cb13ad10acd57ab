// The calibration solver on projected synthetic markers: its cost through ceres::GradientChecker,
// exact data -> exact recovery of a perturbed camera and zero offsets, noisy data inside the
// reported uncertainty, what the data cannot see held and named (a drive that never steers, a
// log without the rover's readings, camera z against the axle heights), too few frames refused.
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <string>

#include "estimate/projected.h"
#include "optikin/calibrate/calibrator.h"
#include "optikin/core/error.h"
#include "optikin/estimate/costs.h"
#include "optikin/io/rover_io.h"
#include "optikin/sim/synth.h"

namespace optikin::calibrate {
namespace {

using kinematics::Rigid3d;

const std::string kRover = std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml";

const io::RoverSetup& Rig() {
  static const io::RoverSetup s = io::ReadRoverSetup(kRover);
  return s;
}
const kinematics::RoverModel& Nominal() { return Rig().rover; }
const camera::Camera& Cam() { return Rig().camera; }

// The calibration preset's truth: 1 deg of camera rotation about each axis, 5 mm, 2 deg of
// steering and 1 deg of roll offsets.
const kinematics::RoverModel& Truth() {
  static const kinematics::RoverModel t = sim::Perturb(Nominal(), sim::CalibrationPerturbation());
  return t;
}

// A calibration drive: every joint swept through much of its range at its own rate.
std::vector<double> DriveAt(double t, bool steer = true) {
  const double d = steer ? 0.45 * std::sin(2 * kPi * t / 17) : 0.0;
  return {0.2 * std::sin(2 * kPi * t / 7),
          0.03 * std::sin(2 * kPi * t / 5),
          0.2 * std::sin(2 * kPi * t / 6 + 1),
          0.03 * std::sin(2 * kPi * t / 9 + 2),
          d,
          -d,
          1.0 * t,
          1.1 * t,
          0.9 * t,
          1.05 * t};
}

struct DriveOptions {
  int frames = 80;
  double sigma_px = 0;         // 0: exact bearings
  double reference_scale = 0;  // the readings' noise, in units of their stated sigma
  bool steer = true;
  bool reference = true;
  std::uint64_t seed = 1;
  // Each tag corner's error that is the same in every frame [rad per tangent axis], drawn once
  // per drive (0: none). Its variance is in the corners' stated covariance, as in a measurer
  // whose noise model was fitted to its errors frame by frame.
  double corner_fixed_sigma = 0;
};

// The stated noise of the rover's sensors: 0.15 deg inclinometers, 0.5 mm / 0.2 deg pots.
double ReferenceSigma(int s) {
  const std::string& n = Nominal().state_names[std::size_t(s)];
  if (n.find("roll") != std::string::npos) return DegToRad(0.15);
  if (n.find("height") != std::string::npos) return 0.0005;
  if (n.find("steer") != std::string::npos) return DegToRad(0.2);
  return 0.001;
}

// Frames seen through the true model, bound to the nominal one (the same points).
std::vector<CalibrationFrame> Drive(const DriveOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> g(0, 1);
  testing_projected::ProjectOptions po;
  po.sigma_px = o.sigma_px;
  po.correction = false;
  po.flow = false;
  std::vector<CalibrationFrame> frames;
  const int n = Nominal().num_states();
  std::map<std::string, std::pair<Mat32d, Vec2d>> fixed;  // per corner: a basis and its error
  for (int k = 0; k < o.frames; ++k) {
    const double t = 0.25 * k;
    const std::vector<double> q = DriveAt(t, o.steer);
    CalibrationFrame f;
    f.measurements =
        testing_projected::Project(Truth(), Cam(), q, nullptr, TimestampNs(t * 1e9), 0, po, rng);
    if (o.corner_fixed_sigma > 0)
      for (measure::Measurement& m : f.measurements.measurements) {
        if (m.type != measure::MeasurementType::kTagCorner) continue;
        auto it = fixed.find(m.id);
        if (it == fixed.end())
          it = fixed
                   .emplace(m.id, std::make_pair(camera::TangentBasis(m.obs.bearing),
                                                 Vec2d(g(rng), g(rng)) * o.corner_fixed_sigma))
                   .first;
        m.obs.bearing = (m.obs.bearing + it->second.first * it->second.second).normalized();
        m.obs.tangent_basis = camera::TangentBasis(m.obs.bearing);
        m.obs.cov_tangent += std::pow(o.corner_fixed_sigma, 2) * Mat2d::Identity();
      }
    f.start = Eigen::VectorXd::Constant(n, NAN);
    f.reference = Eigen::VectorXd::Constant(n, NAN);
    f.reference_sigma = Eigen::VectorXd::Constant(n, NAN);
    if (o.reference)
      for (int s = 0; s < n; ++s) {
        f.reference_sigma[s] = ReferenceSigma(s);
        f.reference[s] = q[std::size_t(s)] + o.reference_scale * ReferenceSigma(s) * g(rng);
      }
    else
      for (int s = 0; s < n; ++s) f.start[s] = q[std::size_t(s)];
    frames.push_back(std::move(f));
  }
  return frames;
}

const Parameter& Find(const CalibrationResult& r, const std::string& name) {
  for (const Parameter& p : r.parameters)
    if (p.name == name) return p;
  throw std::runtime_error("no parameter " + name);
}

// The true value of each reported parameter.
double TrueValue(const Parameter& p) {
  const std::string& n = p.name;
  if (n.rfind("camera.rotation_", 0) == 0) {
    const Vec3d w = kinematics::AngleAxisFromRotation(Truth().cam_from_mount.R *
                                                      Nominal().cam_from_mount.R.transpose());
    return w[n.back() - 'x'];
  }
  if (n.rfind("camera.translation_", 0) == 0) return Truth().cam_from_mount.t[n.back() - 'x'];
  return Truth().joints[std::size_t(Truth().JointIndex(n))].zero_offset;
}

TEST(CalibrationCost, GradientsMatchNumericDerivatives) {
  const kinematics::RoverModel& rover = Nominal();
  const int n = rover.num_states();
  std::vector<double> x = DriveAt(3.3), dz(std::size_t(n), 0.0);
  for (int s = 0; s < n; ++s) dz[std::size_t(s)] = 0.01 * std::sin(s + 1.0);
  double w[3] = {0.01, -0.02, 0.015}, tau[3] = {0.003, -0.002, 0.004};
  std::mt19937_64 rng(3);
  for (const bool grouped : {false, true})
    for (const double robust : {0.0, 2.0}) {
      SCOPED_TRACE("robust " + std::to_string(robust) + (grouped ? ", tags whitened whole" : ""));
      // Independent noise, or the correlated corners of fitted edges whitened tag by tag.
      testing_projected::ProjectOptions po;
      po.sigma_px = 0.7;
      po.tag_edge_ends_corr = grouped ? -0.55 : 0.0;
      po.tag_edge_common_sigma_px = grouped ? 0.1 : 0.0;
      po.correction = false;
      po.flow = false;
      const measure::FrameMeasurements f =
          testing_projected::Project(rover, Cam(), x, nullptr, 0, 0, po, rng);
      std::vector<estimate::LinkPoint> points;
      std::vector<const measure::Measurement*> sources;
      for (const auto& m : f.measurements) {
        estimate::LinkPoint p;
        ASSERT_TRUE(estimate::MakeSphereObservation(m.obs, robust, &p));
        p.p_in_link = m.p_in_link;
        p.link = m.link;
        points.push_back(p);
        sources.push_back(&m);
      }
      ASSERT_GT(points.size(), 10u);
      std::vector<estimate::CorrelatedPoints> groups = estimate::GroupTagCorners(&sources, &points);
      EXPECT_EQ(groups.empty(), !grouped);
      const estimate::FrameCalibrationCost cost(rover, rover.cam_from_mount, points, groups);
      ceres::NumericDiffOptions nd;
      nd.ridders_relative_initial_step_size = 1e-5;
      const std::vector<const ceres::Manifold*>* no_manifolds = nullptr;
      ceres::GradientChecker checker(&cost, no_manifolds, nd);
      ceres::GradientChecker::ProbeResults results;
      std::vector<double*> params = {x.data(), dz.data(), w, tau};
      EXPECT_TRUE(checker.Probe(params.data(), 1e-6, &results)) << results.error_log;

      // WhitenTangentRows on the tangent errors' own derivative with respect to the camera
      // translation gives Evaluate's Jacobian block for it.
      const int m = cost.num_residuals();
      std::vector<double> r(static_cast<std::size_t>(m)), Jw(std::size_t(m) * 3),
          Jt(std::size_t(m) * 3);
      std::vector<double> Jx(std::size_t(m * n)), Jz(std::size_t(m * n));
      double* jac[] = {Jx.data(), Jz.data(), Jw.data(), Jt.data()};
      ASSERT_TRUE(cost.Evaluate(params.data(), r.data(), jac));
      std::vector<double> at(static_cast<std::size_t>(n));
      for (int s = 0; s < n; ++s) at[std::size_t(s)] = x[std::size_t(s)] + dz[std::size_t(s)];
      std::vector<kinematics::Rigid3d> poses;
      kinematics::ForwardKinematics(rover, at.data(), &poses);
      kinematics::Rigid3d cam;
      cam.R = kinematics::RotationFromAngleAxis(Vec3d(w[0], w[1], w[2])) * rover.cam_from_mount.R;
      cam.t = rover.cam_from_mount.t + Vec3d(tau[0], tau[1], tau[2]);
      std::vector<double> rows(std::size_t(m) * 3);
      for (std::size_t i = 0; i < cost.points().size(); ++i) {
        const estimate::LinkPoint& o = cost.points()[i];
        const Vec3d p = cam * (poses[std::size_t(o.link)] * o.p_in_link);
        const Vec3d u = p.normalized();
        const Eigen::Matrix<double, 2, 3> de =
            o.basis.transpose() * (Mat3d::Identity() - u * u.transpose()) / p.norm();
        for (int a = 0; a < 2; ++a)
          for (int c = 0; c < 3; ++c)
            rows[(2 * i + std::size_t(a)) * 3 + std::size_t(c)] = de(a, c);
      }
      ASSERT_TRUE(cost.WhitenTangentRows(params.data(), rows.data(), 3));
      double worst = 0, scale = 0;
      for (std::size_t k = 0; k < rows.size(); ++k) {
        worst = std::max(worst, std::abs(rows[k] - Jt[k]));
        scale = std::max(scale, std::abs(Jt[k]));
      }
      EXPECT_LT(worst, 1e-9 * scale);
    }
}

TEST(CalibrationCost, LeftJacobianIsTheDerivativeOfExp) {
  for (const Vec3d& w : {Vec3d(0, 0, 0), Vec3d(1e-5, -2e-5, 3e-6), Vec3d(0.3, -0.2, 0.5)}) {
    const Mat3d J = kinematics::LeftJacobianSO3(w);
    const Vec3d v(0.3, -0.7, 0.2);
    for (int i = 0; i < 3; ++i) {
      Vec3d e = Vec3d::Zero();
      e[i] = 1e-6;
      const Vec3d numeric = (kinematics::RotationFromAngleAxis<double>(w + e) * v -
                             kinematics::RotationFromAngleAxis<double>(w - e) * v) /
                            2e-6;
      const Vec3d Rv = kinematics::RotationFromAngleAxis<double>(w) * v;
      // d (Exp(w) v) / dw e = -[Exp(w) v]x J e = (J e) x Exp(w) v
      EXPECT_NEAR((numeric - Vec3d(J.col(i)).cross(Rv)).norm(), 0, 1e-8) << w.transpose();
    }
  }
}

TEST(Calibrate, ExactDataRecoverTheTruthExactly) {
  const std::vector<CalibrationFrame> frames = Drive({});
  const CalibrationResult r = Calibrate(Nominal(), frames);
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.frames_used, int(frames.size()));
  EXPECT_LT(r.rms_after, 1e-5);
  EXPECT_GT(r.rms_before, 100 * r.rms_after);
  int held = 0;
  for (const Parameter& p : r.parameters) {
    SCOPED_TRACE(p.name);
    if (!p.estimated) {
      ++held;
      continue;
    }
    EXPECT_NEAR(p.after, TrueValue(p), 1e-7);
  }
  // Camera z and the axle heights' zeros move every point alike: one of them is held.
  EXPECT_EQ(held, 1);
  const Parameter& h = Find(r, "rear_axle_height");
  EXPECT_FALSE(h.estimated);
  EXPECT_NE(h.held_because.find("camera.translation_z"), std::string::npos) << h.held_because;
  EXPECT_NE(h.held_because.find("front_axle_height"), std::string::npos) << h.held_because;
  ASSERT_EQ(r.weak_directions.size(), 1u);
  EXPECT_EQ(r.weak_directions[0].held, "rear_axle_height");
  // The calibrated model is the truth.
  EXPECT_LT(
      Eigen::AngleAxisd(r.rover.cam_from_mount.R * Truth().cam_from_mount.R.transpose()).angle(),
      1e-7);
  EXPECT_LT((r.rover.cam_from_mount.t - Truth().cam_from_mount.t).norm(), 1e-7);
  for (std::size_t j = 0; j < Truth().joints.size(); ++j)
    EXPECT_NEAR(r.rover.joints[j].zero_offset, Truth().joints[j].zero_offset, 1e-7)
        << Truth().joints[j].name;
}

TEST(Calibrate, AStartAWholeTurnAwayGivesTheSmallOffset) {
  // The per-frame estimates a turn away from the readings (as a tag's pose can give): the same
  // kinematics, and the offset reported is the small one, not 2 pi more.
  std::vector<CalibrationFrame> frames = Drive({});
  const int s = Nominal().StateIndex("rear_steer");
  for (CalibrationFrame& f : frames) f.start[s] = f.reference[s] - 2 * kPi;
  const CalibrationResult r = Calibrate(Nominal(), frames);
  const Parameter& p = Find(r, "rear_steer");
  EXPECT_NEAR(p.after, TrueValue(p), 1e-7);
  EXPECT_LT(std::abs(r.rover.joints[std::size_t(r.rover.JointIndex("rear_steer"))].zero_offset),
            kPi);
}

TEST(Calibrate, NoisyDataLandInsideTheReportedUncertainty) {
  DriveOptions o;
  o.frames = 100;
  o.sigma_px = 0.3;
  o.reference_scale = 1;
  double sum_sq = 0;
  int count = 0;
  for (const std::uint64_t seed : {11u, 12u, 13u}) {
    o.seed = seed;
    const CalibrationResult r = Calibrate(Nominal(), Drive(o));
    EXPECT_TRUE(r.converged);
    EXPECT_GT(r.variance_factor, 0.7);
    EXPECT_LT(r.variance_factor, 1.3);
    for (const Parameter& p : r.parameters) {
      if (!p.estimated) continue;
      SCOPED_TRACE(p.name + " seed " + std::to_string(seed));
      ASSERT_GT(p.sigma, 0);
      const double z = (p.after - TrueValue(p)) / p.sigma;
      EXPECT_LT(std::abs(z), 3.5);
      sum_sq += z * z;
      ++count;
    }
  }
  // The normalised errors have about unit variance: the sigmas are neither too small nor
  // inflated (33 values: 0.5 .. 1.6 holds with 99% probability).
  const double mean_sq = sum_sq / count;
  EXPECT_GT(mean_sq, 0.5);
  EXPECT_LT(mean_sq, 1.6);
}

// Tag corners whose error is partly the same in every frame (the lens model's error where a
// corner is imaged): averaging over frames does not remove that part, and the reported sigma
// has to say so (CalibrationOptions::tag_corner_bias_sigma): mean squared error/sigma 0.71 with
// it, 3.2 without (8 drives, 11 parameters each).
TEST(Calibrate, CornersFixedErrorsAreInTheReportedUncertainty) {
  DriveOptions o;
  o.frames = 100;
  o.sigma_px = 0.005;
  o.reference_scale = 1;
  o.corner_fixed_sigma = 5e-5;
  double with = 0, without = 0;
  int count = 0;
  for (std::uint64_t seed = 21; seed < 29; ++seed) {
    o.seed = seed;
    const std::vector<CalibrationFrame> frames = Drive(o);
    CalibrationOptions co;
    co.tag_corner_bias_sigma = o.corner_fixed_sigma;
    const CalibrationResult r = Calibrate(Nominal(), frames, co);
    co.tag_corner_bias_sigma = 0;
    const CalibrationResult r0 = Calibrate(Nominal(), frames, co);
    EXPECT_EQ(r.tag_corners, 16);
    EXPECT_EQ(r0.tag_corners, 0);
    for (std::size_t i = 0; i < r.parameters.size(); ++i) {
      const Parameter& p = r.parameters[i];
      if (!p.estimated) continue;
      SCOPED_TRACE(p.name + " seed " + std::to_string(seed));
      ASSERT_GT(p.sigma_fixed, 0);
      ASSERT_LT(p.sigma_fixed, p.sigma);
      EXPECT_EQ(r0.parameters[i].sigma_fixed, 0);
      EXPECT_NEAR(p.after, r0.parameters[i].after, 1e-9);  // the estimate itself is unchanged
      with += std::pow((p.after - TrueValue(p)) / p.sigma, 2);
      without += std::pow((p.after - TrueValue(p)) / r0.parameters[i].sigma, 2);
      ++count;
    }
  }
  std::printf(
      "fixed corner errors: mean squared error/sigma %.2f with them in sigma, %.2f without\n",
      with / count, without / count);
  EXPECT_GT(with / count, 0.35);
  EXPECT_LT(with / count, 1.8);
  EXPECT_GT(without / count, 2.0);
}

TEST(Calibrate, ADriveThatNeverSteersLeavesTheSteeringOffsetsHeld) {
  DriveOptions o;
  o.steer = false;
  const CalibrationResult r = Calibrate(Nominal(), Drive(o));
  for (const char* name : {"front_steer", "rear_steer"}) {
    const Parameter& p = Find(r, name);
    EXPECT_FALSE(p.estimated) << name;
    EXPECT_NE(p.held_because.find("not excited"), std::string::npos) << p.held_because;
    EXPECT_EQ(p.after, p.before);
    EXPECT_EQ(p.sigma, 0);
  }
  EXPECT_EQ(r.rover.joints[std::size_t(r.rover.JointIndex("front_steer"))].zero_offset, 0.0);
  // The rest is still calibrated (the held steering offsets, 2 deg off, are absorbed by the
  // steering states but for a trace).
  EXPECT_TRUE(Find(r, "front_axle_roll").estimated);
  EXPECT_NEAR(Find(r, "front_axle_roll").after, DegToRad(1), DegToRad(0.001));
  EXPECT_NE(FormatReport(r).find("front_steer"), std::string::npos);
}

TEST(Calibrate, WithoutTheRoversReadingsTheZeroOffsetsAreHeldAndNamed) {
  // Without readings, a zero offset is indistinguishable from the joint's state in every frame,
  // and so is camera z from the axle heights; the rest of the camera is seen.
  DriveOptions o;
  o.reference = false;
  const CalibrationResult r = Calibrate(Nominal(), Drive(o));
  for (const Parameter& p : r.parameters) {
    SCOPED_TRACE(p.name);
    if (p.name == "camera.translation_z") {
      EXPECT_FALSE(p.estimated);
      EXPECT_NE(p.held_because.find("joint states absorb it"), std::string::npos) << p.held_because;
    } else if (p.name.rfind("camera.", 0) == 0) {
      EXPECT_TRUE(p.estimated) << p.held_because;
    } else {
      EXPECT_FALSE(p.estimated);
      EXPECT_FALSE(p.held_because.empty());
      EXPECT_EQ(p.after, p.before);
    }
  }
  EXPECT_GE(r.weak_directions.size(), 5u);
}

TEST(Calibrate, TooFewFramesIsAClearError) {
  DriveOptions o;
  o.frames = 5;
  CalibrationOptions co;
  co.source = "some/log";
  try {
    Calibrate(Nominal(), Drive(o), co);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("some/log"), std::string::npos) << m;
    EXPECT_NE(m.find("at least 20 frames"), std::string::npos) << m;
  }
  // Frames in which nothing is seen do not count.
  std::vector<CalibrationFrame> empty = Drive({});
  for (auto& f : empty) f.measurements.measurements.clear();
  EXPECT_THROW(Calibrate(Nominal(), empty, co), InputError);
}

TEST(Calibrate, ANegativeFixedCornerErrorIsAClearError) {
  CalibrationOptions co;
  co.tag_corner_bias_sigma = -1e-5;
  try {
    CheckOptions(Nominal(), co);
    FAIL() << "no error";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("--tag-corner-fixed-sigma"), std::string::npos)
        << e.what();
  }
}

TEST(Calibrate, HoldingEverythingIsAClearError) {
  CalibrationOptions co;
  co.camera = false;
  co.offsets = std::vector<std::string>{};
  EXPECT_THROW(Calibrate(Nominal(), Drive({}), co), InputError);
  CalibrationOptions bad;
  bad.offsets = std::vector<std::string>{"no_such_joint"};
  EXPECT_THROW(Calibrate(Nominal(), Drive({}), bad), UsageError);
  CalibrationOptions bad_hold;
  bad_hold.hold = {"camera.rotation_w"};
  EXPECT_THROW(Calibrate(Nominal(), Drive({}), bad_hold), UsageError);
}

TEST(Calibrate, HeldParametersStayAtTheRoverFilesValues) {
  CalibrationOptions co;
  co.hold = {"camera.translation_z", "rear_steer"};
  const CalibrationResult r = Calibrate(Nominal(), Drive({}), co);
  EXPECT_FALSE(Find(r, "camera.translation_z").estimated);
  EXPECT_EQ(Find(r, "camera.translation_z").held_because, "held on request");
  EXPECT_EQ(r.rover.cam_from_mount.t[2], Nominal().cam_from_mount.t[2]);
  EXPECT_FALSE(Find(r, "rear_steer").estimated);
  // With camera z held, the axle heights' zeros are seen.
  EXPECT_TRUE(Find(r, "front_axle_height").estimated);
  EXPECT_TRUE(Find(r, "rear_axle_height").estimated);
}

TEST(ReferenceAtFrames, FitsALineThroughTheReadingsAroundEachFrame) {
  io::JointTable table;
  table.joints = {"a", "b"};
  for (int k = 0; k < 200; ++k) {
    const double t = 0.003 + 0.02 * k;  // 50 Hz
    table.timestamps_ns.push_back(TimestampNs(std::llround(t * 1e9)));
    table.rows.push_back({1 + 2 * t, k % 2 ? io::JointTable::kEmpty : -t});
  }
  const std::vector<TimestampNs> t = {1'000'000'000, 2'010'000'000, 10'000'000'000};
  std::vector<Eigen::VectorXd> value, sigma;
  ReferenceAtFrames(table, {"a", "b", "c"}, {0.1, 0.2, 0.3}, t, 100'000'000, &value, &sigma);
  ASSERT_EQ(value.size(), 3u);
  EXPECT_NEAR(value[0][0], 3.0, 1e-9);
  EXPECT_NEAR(value[1][0], 1 + 2 * 2.01, 1e-9);
  // Ten readings in +-0.1 s: the line's value at the middle has sigma / sqrt(10).
  EXPECT_NEAR(sigma[0][0], 0.1 / std::sqrt(10.0), 0.005);
  EXPECT_NEAR(value[0][1], -1.0, 1e-9);
  EXPECT_GT(sigma[0][1], sigma[0][0]);   // every other cell empty: fewer readings
  EXPECT_TRUE(std::isnan(value[0][2]));  // no such joint in the table
  EXPECT_TRUE(std::isnan(value[2][0]));  // after the last reading
}

}  // namespace
}  // namespace optikin::calibrate
