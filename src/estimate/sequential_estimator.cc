#include "optikin/estimate/sequential_estimator.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "optikin/core/error.h"
#include "optikin/estimate/costs.h"

namespace optikin::estimate {

using kinematics::JointType;
using kinematics::Rigid3d;
using measure::MeasurementType;

namespace {

double WrapPi(double a) { return std::remainder(a, 2 * kPi); }

// Rate sigma of a joint carried without measurements: the same defaults as the joint method.
double CarrySigmaPerS(const kinematics::Joint& j) {
  return j.type == JointType::kPrismatic ? 0.05 : 0.5;
}

}  // namespace

SequentialEstimator::SequentialEstimator(const kinematics::RoverModel& rover,
                                         const SequentialOptions& options)
    : rover_(rover), options_(options) {
  const int n = rover.num_states();
  // The movable joints from the mount to each link, each with the state that moves it: its own,
  // or for a mimic (an Ackermann knuckle) the state of the joint it follows.
  std::vector<int> root_state(rover.joints.size(), -1);
  for (std::size_t j = 0; j < rover.joints.size(); ++j) {
    int root = int(j);
    while (rover.joint_state_index[std::size_t(root)] < 0 &&
           rover.joint_mimic_source[std::size_t(root)] >= 0)
      root = rover.joint_mimic_source[std::size_t(root)];
    if (rover.joints[j].movable()) root_state[j] = rover.joint_state_index[std::size_t(root)];
  }
  std::vector<std::vector<int>> chain(rover.links.size());
  for (std::size_t j = 0; j < rover.joints.size(); ++j) {
    chain[std::size_t(rover.joint_child_link[j])] = chain[std::size_t(rover.joint_parent_link[j])];
    if (root_state[j] >= 0) chain[std::size_t(rover.joint_child_link[j])].push_back(int(j));
  }
  std::vector<bool> placed(std::size_t(n), false);
  KinematicsJacobian kin(rover);
  const std::vector<double> zero(std::size_t(n), 0.0);
  kin.Update(zero.data());
  // Wheels first: a wheel's own joint is placed by the flow, not by markers.
  for (std::size_t j = 0; j < rover.joints.size(); ++j) {
    const int child = rover.joint_child_link[j], s = rover.joint_state_index[j];
    if (s < 0 || !rover.links[std::size_t(child)].wheel) continue;
    const kinematics::Joint& joint = rover.joints[j];
    if (joint.type != JointType::kRevolute || std::abs(std::abs(joint.axis[0]) - 1) > 1e-9)
      throw UnsupportedError("sequential method: wheel joint '" + joint.name +
                             "' must turn about its wheel's x axis (the tread's axis)");
    wheels_.push_back({int(j), child, s, rover.links[std::size_t(child)].wheel->radius,
                       joint.axis[0] > 0 ? 1.0 : -1.0});
    placed[std::size_t(s)] = true;
  }
  // The states a link's markers would place, given those placed before.
  const auto new_states = [&](int l, const std::vector<bool>& before) {
    std::vector<int> out;
    for (const int cj : chain[std::size_t(l)]) {
      const int s = root_state[std::size_t(cj)];
      if (!before[std::size_t(s)] && std::find(out.begin(), out.end(), s) == out.end())
        out.push_back(s);
    }
    std::sort(out.begin(), out.end());
    return out;
  };
  std::vector<std::vector<bool>> placed_before;  // per stage: what was placed before it
  for (std::size_t j = 0; j < rover.joints.size(); ++j) {
    const int l = rover.joint_child_link[j];
    const kinematics::Link& link = rover.links[std::size_t(l)];
    if (link.tags.empty() && link.colour_markers.empty()) continue;
    // A link whose markers place the same states as an earlier stage's links joins that stage
    // (both knuckles of an Ackermann axle, two plates on one axle).
    int stage = -1;
    std::vector<int> states;
    for (std::size_t i = 0; i < stages_.size() && stage < 0; ++i)
      if (new_states(l, placed_before[i]) == stages_[i].states) stage = int(i);
    if (stage < 0) {
      states = new_states(l, placed);
      if (states.empty()) continue;
    } else {
      states = stages_[std::size_t(stage)].states;
    }
    // The link's markers move in the plane normal to the one revolute joint among these.
    StageLink sl{l, -1};
    for (const int cj : chain[std::size_t(l)]) {
      if (!std::binary_search(states.begin(), states.end(), root_state[std::size_t(cj)]) ||
          rover.joints[std::size_t(cj)].type != JointType::kRevolute)
        continue;
      if (sl.plane_joint >= 0)
        throw UnsupportedError("sequential method: the markers of link '" + link.name +
                               "' move with two new revolute joints ('" +
                               rover.joints[std::size_t(sl.plane_joint)].name + "', '" +
                               rover.joints[std::size_t(cj)].name + "'), not in one plane");
      sl.plane_joint = cj;
    }
    if (sl.plane_joint < 0)
      throw UnsupportedError("sequential method: the markers of link '" + link.name +
                             "' only translate; there is no plane to intersect");
    const Vec3d a = kin.axis_in_mount(sl.plane_joint);
    for (const int cj : chain[std::size_t(l)]) {
      if (!std::binary_search(states.begin(), states.end(), root_state[std::size_t(cj)])) continue;
      if (rover.joints[std::size_t(cj)].type == JointType::kPrismatic &&
          std::abs(kin.axis_in_mount(cj).dot(a)) > 1e-6)
        throw UnsupportedError("sequential method: joint '" + rover.joints[std::size_t(cj)].name +
                               "' moves the markers of link '" + link.name +
                               "' out of the plane of '" +
                               rover.joints[std::size_t(sl.plane_joint)].name + "'");
    }
    if (stage >= 0) {
      stages_[std::size_t(stage)].links.push_back(sl);
      continue;
    }
    placed_before.push_back(placed);
    for (const int s : states) placed[std::size_t(s)] = true;
    stages_.push_back({{sl}, states});
  }
  for (int s = 0; s < n; ++s)
    if (!placed[std::size_t(s)])
      throw UnsupportedError("sequential method: no markers or wheel place joint '" +
                             rover.state_names[std::size_t(s)] + "'");
  wheel_rate_ = Eigen::VectorXd::Zero(n);
}

void SequentialEstimator::Reset() {
  have_prev_ = false;
  wheel_rate_.setZero();
}

std::vector<bool> SequentialEstimator::Geometry(const measure::FrameMeasurements& frame,
                                                Eigen::VectorXd* state,
                                                Eigen::MatrixXd* cov) const {
  const int n = rover_.num_states();
  std::vector<bool> got(std::size_t(n), false);
  if (cov) cov->setZero(n, n);
  KinematicsJacobian kin(rover_);
  kin.Update(state->data());
  const Rigid3d mount_from_cam = rover_.cam_from_mount.Inverse();
  const Vec3d c = mount_from_cam.t;
  Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor> J(3, n);
  for (const Stage& st : stages_) {
    // Each ray meets the plane its marker moves in: normal = its link's revolute axis of the
    // stage, through the marker's position (its offset along the axis does not change with the
    // stage's joints).
    struct Hit {
      int link;
      Vec3d p_in_link, q_in_mount;
      double w;
    };
    std::vector<Hit> hits;
    for (const StageLink& sl : st.links) {
      const Vec3d a = kin.axis_in_mount(sl.plane_joint);
      for (const measure::Measurement& m : frame.measurements) {
        if (m.link != sl.link ||
            (m.type != MeasurementType::kTagCorner && m.type != MeasurementType::kColourMarker))
          continue;
        const Vec3d d = mount_from_cam.R * m.obs.bearing;
        const double cos_plane = a.dot(d);
        if (std::abs(cos_plane) < options_.min_plane_cos) continue;
        const double offset = a.dot(kin.mount_from_link(sl.link) * m.p_in_link);
        const double s = (offset - a.dot(c)) / cos_plane;
        if (!(s > 0)) continue;
        const double sigma_b = std::sqrt(std::max(0.5 * m.obs.cov_tangent.trace(), 1e-14));
        const double sigma_q = s * sigma_b / std::abs(cos_plane);
        hits.push_back({sl.link, m.p_in_link, c + s * d, 1 / (sigma_q * sigma_q)});
      }
    }
    const int k = int(st.states.size());
    if (int(hits.size()) < (k > 1 ? 2 : 1)) continue;
    // Weighted Gauss-Newton on the stage's joints: model points onto the intersections.
    Eigen::MatrixXd H(k, k);
    double chi2 = 0;
    bool ok = true;
    for (int it = 0; it < 20; ++it) {
      H.setZero();
      Eigen::VectorXd g = Eigen::VectorXd::Zero(k);
      chi2 = 0;
      for (const Hit& h : hits) {
        const Vec3d p = kin.mount_from_link(h.link) * h.p_in_link;
        const Vec3d e = p - h.q_in_mount;
        kin.PointJacobian(h.link, p, J.data());
        Eigen::Matrix<double, 3, Eigen::Dynamic> Js(3, k);
        for (int i = 0; i < k; ++i) Js.col(i) = J.col(st.states[std::size_t(i)]);
        H += h.w * Js.transpose() * Js;
        g += h.w * Js.transpose() * e;
        chi2 += h.w * e.squaredNorm();
      }
      Eigen::LDLT<Eigen::MatrixXd> ldlt(H);
      if (ldlt.info() != Eigen::Success || !(H.determinant() > 0)) {
        ok = false;
        break;
      }
      const Eigen::VectorXd step = -ldlt.solve(g);
      if (!step.allFinite()) {
        ok = false;
        break;
      }
      for (int i = 0; i < k; ++i) {
        const int s = st.states[std::size_t(i)];
        const kinematics::Joint& joint =
            rover_.joints[std::size_t(rover_.JointIndex(rover_.state_names[std::size_t(s)]))];
        (*state)[s] = std::clamp((*state)[s] + step[i], joint.lower - joint.zero_offset,
                                 joint.upper - joint.zero_offset);
      }
      kin.Update(state->data());
      if (step.norm() < 1e-12) break;
    }
    if (!ok) continue;
    const int dof = 2 * int(hits.size()) - k;
    const double scale = dof > 0 ? std::max(1.0, chi2 / dof) : 1.0;
    const Eigen::MatrixXd C = H.inverse() * scale;
    for (int i = 0; i < k; ++i) {
      got[std::size_t(st.states[std::size_t(i)])] = true;
      if (cov)
        for (int j = 0; j < k; ++j)
          (*cov)(st.states[std::size_t(i)], st.states[std::size_t(j)]) = C(i, j);
    }
  }
  return got;
}

StateEstimate SequentialEstimator::Estimate(const measure::FrameMeasurements& frame) {
  const int n = rover_.num_states();
  StateEstimate out;
  out.timestamp_ns = frame.timestamp_ns;
  out.status.estimated = true;
  out.status.converged = true;
  double dt = 0;
  if (have_prev_) {
    const TimestampNs gap = frame.timestamp_ns - prev_.timestamp_ns;
    dt = double(gap) * 1e-9;
    if (nominal_period_ns_ <= 0 || gap < nominal_period_ns_) nominal_period_ns_ = gap;
    out.status.frame_dropped = gap > nominal_period_ns_ * 3 / 2;
    out.state = prev_.state;
    out.covariance = prev_.covariance;
  } else {
    out.status.initialised = true;
    out.state = Eigen::VectorXd::Zero(n);
    out.covariance = Eigen::MatrixXd::Zero(n, n);
  }
  for (const auto& m : frame.measurements) ++out.status.used[std::size_t(m.type)];
  Eigen::MatrixXd cov;
  const std::vector<bool> got = Geometry(frame, &out.state, &cov);
  out.observed.assign(std::size_t(n), false);
  for (std::size_t j = 0; j < rover_.joints.size(); ++j) {
    const int s = rover_.joint_state_index[j];
    if (s < 0) continue;
    if (got[std::size_t(s)]) {
      out.observed[std::size_t(s)] = true;
      for (int i = 0; i < n; ++i) out.covariance(s, i) = out.covariance(i, s) = 0;
      for (int i = 0; i < n; ++i)
        if (got[std::size_t(i)]) out.covariance(s, i) = cov(s, i);
    } else if (std::find_if(wheels_.begin(), wheels_.end(),
                            [&](const Wheel& w) { return w.state == s; }) == wheels_.end()) {
      // Carried: the last value, its variance growing.
      const double sd = have_prev_ ? CarrySigmaPerS(rover_.joints[j]) * dt
                                   : (rover_.joints[j].type == JointType::kPrismatic ? 0.03 : 0.3);
      out.covariance(s, s) += sd * sd;
    }
  }
  // Wheels: flow projected onto the cylinder in both frames, then correction markers.
  const bool flow = have_prev_ && frame.prev_timestamp_ns == prev_.timestamp_ns;
  KinematicsJacobian cur(rover_), prev(rover_);
  cur.Update(out.state.data());
  if (have_prev_) prev.Update(prev_.state.data());
  for (const Wheel& w : wheels_) {
    const int s = w.state;
    const kinematics::Joint& joint = rover_.joints[std::size_t(w.joint)];
    // The wheel's joint frame at this frame's axle and steering: where this frame's bearings
    // (flow, correction markers) meet the cylinder.
    const Rigid3d cam_from_joint = rover_.cam_from_mount * cur.mount_from_joint(w.joint);
    std::vector<double> deltas;
    if (flow) {
      const Rigid3d cam_from_link_prev = rover_.cam_from_mount * prev.mount_from_link(w.link);
      const Rigid3d joint_from_mount_prev = prev.mount_from_joint(w.joint).Inverse();
      for (const auto& m : frame.measurements) {
        if (m.type != MeasurementType::kFlow || m.link != w.link) continue;
        Vec3d p_link_prev, p_joint;
        if (!RayCylinder(cam_from_link_prev, m.bearing_prev, w.radius, &p_link_prev) ||
            !RayCylinder(cam_from_joint, m.obs.bearing, w.radius, &p_joint))
          continue;
        const Vec3d p_joint_prev =
            joint_from_mount_prev * (prev.mount_from_link(w.link) * p_link_prev);
        const double psi_prev = std::atan2(p_joint_prev[2], p_joint_prev[1]);
        const double psi = std::atan2(p_joint[2], p_joint[1]);
        deltas.push_back(WrapPi(psi - psi_prev) / w.axis_sign);
      }
    }
    bool moved = false;
    if (deltas.size() >= 3) {
      std::vector<double> sorted = deltas;
      std::nth_element(sorted.begin(), sorted.begin() + long(sorted.size() / 2), sorted.end());
      const double med = sorted[sorted.size() / 2];
      std::vector<double> dev;
      for (double d : deltas) dev.push_back(std::abs(d - med));
      std::nth_element(dev.begin(), dev.begin() + long(dev.size() / 2), dev.end());
      const double tol = std::max(options_.outlier_mads * 1.4826 * dev[dev.size() / 2], 1e-5);
      double sum = 0, sum2 = 0;
      int k = 0;
      for (double d : deltas)
        if (std::abs(d - med) <= tol) {
          sum += d;
          sum2 += d * d;
          ++k;
        }
      if (k >= 3) {
        const double mean = sum / k;
        const double var =
            std::max(std::max(sum2 / k - mean * mean, 0.0) / (k - 1),
                     options_.flow_step_sigma_floor * options_.flow_step_sigma_floor) +
            1e-10;
        out.state[s] = prev_.state[s] + mean;
        out.covariance(s, s) = prev_.covariance(s, s) + var;
        wheel_rate_[s] = dt > 0 ? mean / dt : 0;
        moved = true;
      }
    }
    if (!moved) {
      if (have_prev_) {
        out.state[s] = prev_.state[s] + wheel_rate_[s] * dt;
        const double sd = options_.wheel_rate_sigma * dt;
        out.covariance(s, s) = prev_.covariance(s, s) + sd * sd;
      } else {
        out.state[s] = 0;
        out.covariance(s, s) = options_.initial_wheel_sigma * options_.initial_wheel_sigma;
      }
    }
    // The poster's reset: a correction marker gives the wheel's angle outright, its bearing
    // intersected with the wheel's cylinder at this frame's axle and steering (the measurement's
    // own `wheel_angle` was read in the measurer's predicted pose: ~8 mrad off on dataset3).
    // Its variance is the bearing's carried through that intersection.
    for (const auto& m : frame.measurements) {
      if (m.type != MeasurementType::kCorrectionMarker || m.link != w.link) continue;
      const double psi_in_link = std::atan2(m.p_in_link[2], m.p_in_link[1]);
      const auto angle = [&](const Vec3d& bearing, double* physical) {
        Vec3d p_joint;
        if (!RayCylinder(cam_from_joint, bearing, w.radius, &p_joint)) return false;
        *physical = WrapPi(std::atan2(p_joint[2], p_joint[1]) - psi_in_link) / w.axis_sign;
        return true;
      };
      double physical = 0;
      if (!angle(m.obs.bearing, &physical)) continue;
      Eigen::RowVector2d J;
      bool ok = true;
      constexpr double kStep = 1e-6;  // [rad] on the sphere
      for (int i = 0; i < 2 && ok; ++i) {
        double moved_angle = 0;
        ok = angle((m.obs.bearing + kStep * m.obs.tangent_basis.col(i)).normalized(), &moved_angle);
        J[i] = WrapPi(moved_angle - physical) / kStep;
      }
      if (!ok) continue;
      const double measured = physical - joint.zero_offset;
      out.state[s] = measured + 2 * kPi * std::round((out.state[s] - measured) / (2 * kPi));
      out.covariance(s, s) = std::max(double(J * m.obs.cov_tangent * J.transpose()), 1e-12);
      moved = true;
    }
    out.observed[std::size_t(s)] = moved;
  }
  prev_ = out;
  have_prev_ = true;
  return out;
}

}  // namespace optikin::estimate
