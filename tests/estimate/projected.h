// Measurements made by projecting the rover model (no rendering): every visible tag corner,
// colour marker and correction marker, and flow tracks on tread points between two states, with
// pixel noise of a given sigma (0: exact bearings). Shared by the estimator tests and benchmark.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Cholesky>

#include "optikin/camera/sphere.h"
#include "optikin/estimate/estimate.h"
#include "optikin/io/rover_io.h"
#include "optikin/measure/measurer.h"

namespace testing_projected {

using optikin::Mat2d;
using optikin::Vec2d;
using optikin::Vec3d;
namespace measure = optikin::measure;

// The default rover and its camera (calib/rover.yaml), read once.
inline const optikin::io::RoverSetup& DefaultRig() {
  static const optikin::io::RoverSetup s =
      optikin::io::ReadRoverSetup(std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml");
  return s;
}

// A pixel measurement with noise: the bearing of the noisy pixel, and its covariance.
inline bool Observe(const optikin::camera::Camera& cam, const Vec2d& uv_true, double sigma_px,
                    std::mt19937_64& rng, optikin::camera::BearingMeasurement* obs, Vec2d* uv) {
  std::normal_distribution<double> g(0, 1);
  *uv = uv_true;
  if (sigma_px > 0) *uv += sigma_px * Vec2d(g(rng), g(rng));
  const double s = sigma_px > 0 ? sigma_px : 0.01;
  if (!optikin::camera::PixelToBearing(cam, *uv, s * s * Mat2d::Identity(), obs)) return false;
  return true;
}

// A smooth drive of the default rover (its 10 states), shared by the estimator tests and
// benchmark: every joint moving, the wheels turning ~0.2 rad per 0.1 s frame.
// The derivative of a point fixed on `link` (mount frame) with respect to state `s` at x, by
// central differences of the forward kinematics (step 1e-6).
inline Vec3d NumericPointDerivative(const optikin::kinematics::RoverModel& rover,
                                    const std::vector<double>& x, std::size_t link,
                                    const Vec3d& p_in_link, int s) {
  std::vector<double> xp = x, xm = x;
  xp[std::size_t(s)] += 1e-6;
  xm[std::size_t(s)] -= 1e-6;
  std::vector<optikin::kinematics::Rigid3d> pp, pm;
  optikin::kinematics::ForwardKinematics(rover, xp.data(), &pp);
  optikin::kinematics::ForwardKinematics(rover, xm.data(), &pm);
  return (pp[link] * p_in_link - pm[link] * p_in_link) / 2e-6;
}

inline std::vector<double> StateAt(double t) {
  return {0.08 * std::sin(0.7 * t),
          0.015 * std::sin(0.5 * t + 1),
          -0.06 * std::sin(0.6 * t + 2),
          -0.01 * std::cos(0.4 * t),
          0.2 * std::sin(0.3 * t),
          -0.15 * std::sin(0.35 * t + 0.5),
          0.1 + 1.9 * t,
          0.2 + 2.0 * t,
          0.15 + 1.85 * t,
          0.25 + 2.05 * t};
}

struct ProjectOptions {
  double sigma_px = 0;  // tags and colour markers
  // Non-zero: a tag's corners get the correlated noise of corners fitted as the intersections
  // of its edges' lines (measure::TagCornerCovariance), with their cross-covariances reported.
  double tag_edge_ends_corr = 0;
  double tag_edge_common_sigma_px = 0;  // with it, an offset common to a tag's four edges
  // With the correlated noise: every tag corner seen this far [rad] further from the optical
  // axis than it is (the joint estimator's polar bias).
  double tag_polar_bias = 0;
  double correction_sigma_px = 0.5;
  double flow_sigma_px = 0.2;
  int tracks_per_wheel = 40;
  bool correction = true;
  bool flow = true;
};

// The frame at `state`; flow from `prev_state` (null: none) at time prev_t.
inline measure::FrameMeasurements Project(const optikin::kinematics::RoverModel& rover,
                                          const optikin::camera::Camera& cam,
                                          const std::vector<double>& state,
                                          const std::vector<double>* prev_state,
                                          optikin::TimestampNs t, optikin::TimestampNs prev_t,
                                          const ProjectOptions& o, std::mt19937_64& rng) {
  measure::FrameMeasurements f;
  f.timestamp_ns = t;
  const std::vector<measure::Measurement> model =
      measure::ProjectModelPoints(rover, cam, state.data());
  const bool correlated = o.tag_edge_ends_corr != 0 && o.sigma_px > 0;
  if (correlated) {
    // Each tag seen whole: its eight pixel values drawn jointly.
    std::map<std::string, std::array<int, 4>> tags;
    for (std::size_t i = 0; i < model.size(); ++i) {
      const measure::Measurement& m = model[i];
      if (m.type != measure::MeasurementType::kTagCorner) continue;
      const std::size_t colon = m.id.find(':');
      auto& idx =
          tags.try_emplace(m.id.substr(0, colon), std::array<int, 4>{-1, -1, -1, -1}).first->second;
      idx[std::size_t(std::stoi(m.id.substr(colon + 1)))] = int(i);
    }
    std::normal_distribution<double> g(0, 1);
    for (const auto& [tag, idx] : tags) {
      if (std::find(idx.begin(), idx.end(), -1) != idx.end()) continue;
      std::array<Vec2d, 4> q;
      for (std::size_t k = 0; k < 4; ++k) q[k] = model[std::size_t(idx[k])].pixel;
      Eigen::Matrix<double, 8, 8> C;
      if (!measure::TagCornerCovariance(q, o.sigma_px, o.tag_edge_ends_corr,
                                        o.tag_edge_common_sigma_px, &C))
        continue;
      Eigen::Matrix<double, 8, 1> z;
      for (int r = 0; r < 8; ++r) z[r] = g(rng);
      const Eigen::Matrix<double, 8, 1> d = C.llt().matrixL() * z;
      std::array<measure::Measurement, 4> out;
      std::array<Mat2d, 4> M;
      bool ok = true;
      for (std::size_t k = 0; k < 4 && ok; ++k) {
        out[k] = model[std::size_t(idx[k])];
        out[k].pixel = q[k] + d.segment<2>(2 * int(k));
        if (o.tag_polar_bias != 0) {
          Vec3d b;
          ok = cam.Unproject(out[k].pixel, &b);
          const Vec3d away = b.normalized() * b.normalized().z() - Vec3d::UnitZ();
          ok = ok && away.norm() > 1e-9 &&
               cam.Project((b.normalized() + o.tag_polar_bias * away.normalized()).normalized(),
                           &out[k].pixel);
        }
        ok = ok &&
             optikin::camera::PixelToBearing(cam, out[k].pixel,
                                             C.block<2, 2>(2 * int(k), 2 * int(k)), &out[k].obs) &&
             optikin::camera::TangentFromPixelJacobian(cam, out[k].obs.bearing,
                                                       out[k].obs.tangent_basis, &M[k]);
      }
      if (!ok) continue;
      for (std::size_t k = 0; k < 4; ++k) {
        const int k1 = int(k + 1) % 4, k2 = int(k + 2) % 4;
        out[k].cov_tangent_next =
            M[k] * C.block<2, 2>(2 * int(k), 2 * k1) * M[std::size_t(k1)].transpose();
        out[k].cov_tangent_opposite =
            M[k] * C.block<2, 2>(2 * int(k), 2 * k2) * M[std::size_t(k2)].transpose();
        f.measurements.push_back(out[k]);
      }
    }
  }
  for (measure::Measurement m : model) {
    if (correlated && m.type == measure::MeasurementType::kTagCorner) continue;
    if (m.type == measure::MeasurementType::kCorrectionMarker) {
      if (!o.correction) continue;
      const double s = o.correction_sigma_px > 0 ? o.correction_sigma_px : 0.01;
      Vec2d uv;
      if (!Observe(cam, m.pixel, o.correction_sigma_px, rng, &m.obs, &uv)) continue;
      // The wheel angle the marker implies (exact, as a noiseless detector would give).
      const int j = [&] {
        for (std::size_t k = 0; k < rover.joints.size(); ++k)
          if (rover.joint_child_link[k] == m.link) return int(k);
        return -1;
      }();
      const double q = optikin::kinematics::JointValue(rover, j, state.data());
      m.wheel_angle =
          std::fmod(std::fmod(q, 2 * optikin::kPi) + 2 * optikin::kPi, 2 * optikin::kPi);
      m.wheel_angle_sigma = s / 150.0;  // ~150 px per radian of tread at this range
      f.measurements.push_back(m);
      continue;
    }
    Vec2d uv;
    if (!Observe(cam, m.pixel, o.sigma_px, rng, &m.obs, &uv)) continue;
    m.pixel = uv;
    f.measurements.push_back(m);
  }
  if (o.flow && prev_state) {
    f.prev_timestamp_ns = prev_t;
    std::vector<optikin::kinematics::Rigid3d> poses, prev_poses;
    optikin::kinematics::ForwardKinematics(rover, state.data(), &poses);
    optikin::kinematics::ForwardKinematics(rover, prev_state->data(), &prev_poses);
    std::uniform_real_distribution<double> u01(0, 1);
    for (std::size_t l = 0; l < rover.links.size(); ++l) {
      if (!rover.links[l].wheel) continue;
      const auto& w = *rover.links[l].wheel;
      int made = 0;
      for (int attempt = 0; attempt < 400 && made < o.tracks_per_wheel; ++attempt) {
        const double phi = 2 * optikin::kPi * u01(rng), x = (u01(rng) - 0.5) * w.width * 0.9;
        const Vec3d p(x, w.radius * std::sin(phi), w.radius * std::cos(phi));
        const Vec3d n(0, std::sin(phi), std::cos(phi));
        const auto cam_prev = rover.cam_from_mount * prev_poses[l];
        const auto cam_cur = rover.cam_from_mount * poses[l];
        const Vec3d a = cam_prev * p, b = cam_cur * p;
        if ((cam_prev.R * n).dot(-a) < 0.3 * a.norm() || (cam_cur.R * n).dot(-b) < 0.3 * b.norm())
          continue;
        Vec2d uva, uvb;
        if (!cam.Project(a, &uva) || !cam.Project(b, &uvb) || !cam.InImage(uva) ||
            !cam.InImage(uvb))
          continue;
        measure::Measurement m;
        m.type = measure::MeasurementType::kFlow;
        m.link = int(l);
        m.link_name = rover.links[l].name;
        m.id = m.link_name + ":" + std::to_string(made);
        m.pixel_prev = uva;
        m.bearing_prev = a.normalized();
        Vec2d uv;
        if (!Observe(cam, uvb, o.flow_sigma_px, rng, &m.obs, &uv)) continue;
        m.pixel = uv;
        f.measurements.push_back(m);
        ++made;
      }
    }
  }
  return f;
}

// Frames 0..frames-1 of the drive (StateAt, 10 frames/s) of the default rover through an
// estimator, each frame's measurements passed to `edit` first (null: none).
template <typename Est>
std::vector<optikin::estimate::StateEstimate> RunDrive(
    Est& est, int frames, const ProjectOptions& po, std::uint64_t seed,
    const std::function<void(int, measure::FrameMeasurements*)>& edit = nullptr) {
  constexpr optikin::TimestampNs kPeriod = 100'000'000;
  std::mt19937_64 rng(seed);
  std::vector<optikin::estimate::StateEstimate> out;
  std::vector<double> prev;
  for (int k = 0; k < frames; ++k) {
    const std::vector<double> x = StateAt(0.1 * k);
    auto f = Project(DefaultRig().rover, DefaultRig().camera, x, k > 0 ? &prev : nullptr,
                     k * kPeriod, (k - 1) * kPeriod, po, rng);
    if (edit) edit(k, &f);
    out.push_back(est.Estimate(f));
    prev = x;
  }
  return out;
}

}  // namespace testing_projected
