#include "wheel_consensus.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

namespace optikin::estimate {

using kinematics::Rigid3d;

std::map<int, double> ImpliedRotations(const kinematics::RoverModel& rover,
                                       const KinematicsJacobian& at_prev,
                                       const KinematicsJacobian& at_guess,
                                       const std::map<int, std::vector<FlowObservation>>& tracks,
                                       int min_tracks) {
  std::map<int, double> out;
  for (const auto& [j, obs] : tracks) {
    if (int(obs.size()) < min_tracks) continue;
    const int l = rover.joint_child_link[std::size_t(j)];
    const double sign = rover.joints[std::size_t(j)].axis[0] > 0 ? 1.0 : -1.0;
    const Rigid3d cam_from_link_prev = rover.cam_from_mount * at_prev.mount_from_link(l);
    const Rigid3d joint_from_mount_prev = at_prev.mount_from_joint(j).Inverse();
    const Rigid3d cam_from_joint = rover.cam_from_mount * at_guess.mount_from_joint(j);
    std::vector<double> implied;
    for (const FlowObservation& o : obs) {
      Vec3d p_prev, p_now;
      if (!RayCylinder(cam_from_link_prev, o.bearing_prev, o.radius, &p_prev) ||
          !RayCylinder(cam_from_joint, o.basis.col(0).cross(o.basis.col(1)), o.radius, &p_now))
        continue;
      const Vec3d q = joint_from_mount_prev * (at_prev.mount_from_link(l) * p_prev);
      implied.push_back(
          std::remainder(std::atan2(p_now[2], p_now[1]) - std::atan2(q[2], q[1]), 2 * kPi) / sign);
    }
    if (implied.empty()) continue;
    std::nth_element(implied.begin(), implied.begin() + long(implied.size() / 2), implied.end());
    out[j] = implied[implied.size() / 2];
  }
  return out;
}

std::map<int, double> ConsensusRotations(const kinematics::RoverModel& rover,
                                         const KinematicsJacobian& at_prev,
                                         const KinematicsJacobian& at_guess,
                                         const std::map<int, double>& implied) {
  std::map<int, double> out;
  // Every wheel of the rover, for the motion's shape; those of `implied` for its speed.
  struct Wheel {
    int joint;
    double share;    // rolling speed per unit body speed
    double forward;  // rolling speed [m] per radian of the joint
    double parent;   // its parent's turn about the axle [rad, the joint's sense]
  };
  std::vector<Wheel> wheels;
  std::vector<Eigen::RowVector3d> rows;
  for (std::size_t j = 0; j < rover.joints.size(); ++j) {
    const int l = rover.joint_child_link[j];
    if (rover.joint_state_index[j] < 0 || !rover.links[std::size_t(l)].wheel ||
        rover.joints[j].type != kinematics::JointType::kRevolute)
      continue;
    const Rigid3d& pose = at_guess.mount_from_link(l);
    Eigen::Vector2d lateral = pose.R.col(0).head<2>(), p = pose.t.head<2>();
    if (!(lateral.norm() > 0.5)) continue;  // a wheel not upright on the ground
    lateral.normalize();
    rows.push_back(
        Eigen::RowVector3d(lateral.x(), lateral.y(), -p.y() * lateral.x() + p.x() * lateral.y()));
    // A positive angle about -x rolls the wheel forward, along its link's +y.
    const double sense = rover.joints[j].axis[0] < 0 ? 1.0 : -1.0;
    const int parent = rover.joint_parent_link[j];
    wheels.push_back(
        {int(j), 0, sense * rover.links[std::size_t(l)].wheel->radius,
         kinematics::ParentTurnAboutAxis(rover, int(j), at_prev.mount_from_link(parent),
                                         at_guess.mount_from_link(parent))});
  }
  if (wheels.size() < 3) return out;
  // The motion (vx, vy, omega) with no wheel slipping sideways: the least singular vector.
  Eigen::MatrixXd A(int(rows.size()), 3);
  for (std::size_t i = 0; i < rows.size(); ++i) A.row(int(i)) = rows[i];
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector3d u = svd.matrixV().col(2);
  double largest = 0;
  for (std::size_t i = 0; i < wheels.size(); ++i) {
    const int l = rover.joint_child_link[std::size_t(wheels[i].joint)];
    const Rigid3d& pose = at_guess.mount_from_link(l);
    // Forward: up cross the axle (the wheel link's y before the wheel's own turn about x).
    const Eigen::Vector2d lateral = pose.R.col(0).head<2>().normalized(), p = pose.t.head<2>();
    const Eigen::Vector2d heading(-lateral.y(), lateral.x());
    const Eigen::Vector2d v(u[0] - u[2] * p.y(), u[1] + u[2] * p.x());
    wheels[i].share = v.dot(heading);
    largest = std::max(largest, std::abs(wheels[i].share));
  }
  if (!(largest > 0)) return out;
  for (const Wheel& w : wheels) {
    const auto self = implied.find(w.joint);
    if (self == implied.end()) continue;
    std::vector<double> speeds;  // body speed each other wheel implies
    for (const Wheel& o : wheels) {
      const auto it = implied.find(o.joint);
      if (o.joint == w.joint || it == implied.end() || std::abs(o.share) < 0.2 * largest) continue;
      speeds.push_back((it->second + o.parent) * o.forward / o.share);
    }
    if (speeds.size() < 2) continue;
    std::sort(speeds.begin(), speeds.end());
    const std::size_t k = speeds.size();
    const double body = k % 2 ? speeds[k / 2] : 0.5 * (speeds[k / 2 - 1] + speeds[k / 2]);
    out[w.joint] = body * w.share / w.forward - w.parent;
  }
  return out;
}

double AccelerationRatio(const std::vector<bool>& measured, const Eigen::VectorXd& before,
                         const Eigen::VectorXd& after) {
  double sum_before = 0, sum_after = 0;
  for (std::size_t i = 0; i < measured.size(); ++i)
    if (measured[i]) {
      sum_before += before[Eigen::Index(i)];
      sum_after += after[Eigen::Index(i)];
    }
  return std::abs(sum_before) > 0.1 ? std::clamp(sum_after / sum_before, 0.5, 2.0) : 1.0;
}

std::map<int, std::pair<bool, bool>> ConsensusVerdicts(const kinematics::RoverModel& rover,
                                                       const std::map<int, double>& implied,
                                                       const std::map<int, double>& others,
                                                       double period_share, double min_gate) {
  std::map<int, std::pair<bool, bool>> verdict;
  int with_others = 0;
  for (const auto& [j, median] : implied) {
    const auto c = others.find(j);
    const int grousers =
        rover.links[std::size_t(rover.joint_child_link[std::size_t(j)])].wheel->grousers;
    bool agrees = false, against = false;
    if (c != others.end() && grousers > 0) {
      const double period = 2 * kPi / grousers, d = median - c->second;
      const double turns = std::round(d / period);
      agrees = std::abs(d) <= std::max(period_share * period, min_gate);
      against = !agrees && turns != 0 &&
                std::abs(d - turns * period) <= 0.2 * period + 0.1 * std::abs(c->second);
    }
    if (c != others.end() && !agrees) {
      // Or locked onto something that stands still on the tread (a knuckle's shadow, a part in
      // front of it): hardly turning while the others clearly roll.
      against = against || (std::abs(c->second) >= 3 * min_gate &&
                            std::abs(median) <= 0.25 * std::abs(c->second) &&
                            std::abs(median - c->second) > min_gate);
    }
    verdict[j] = {agrees, against};
    with_others += agrees;
  }
  if (with_others < 2)
    for (auto& [j, v] : verdict) v = {false, false};
  return verdict;
}

}  // namespace optikin::estimate
