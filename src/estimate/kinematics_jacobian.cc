#include "optikin/estimate/kinematics_jacobian.h"

#include <ceres/jet.h>

#include <algorithm>
#include <cstring>
#include <string>

#include "optikin/core/error.h"

namespace optikin::estimate {

using kinematics::JointType;
using kinematics::Rigid3d;

KinematicsJacobian::KinematicsJacobian(const kinematics::RoverModel& model) : model_(&model) {
  if (model.num_states() > kMaxStates)
    throw UnsupportedError("rover '" + model.name + "' has " + std::to_string(model.num_states()) +
                           " state joints; the estimators handle at most " +
                           std::to_string(kMaxStates));
  const std::size_t nj = model.joints.size();
  link_joints_.assign(model.links.size(), {});
  for (std::size_t j = 0; j < nj; ++j) {
    const int parent = model.joint_parent_link[j], child = model.joint_child_link[j];
    link_joints_[std::size_t(child)] = link_joints_[std::size_t(parent)];
    if (model.joints[j].movable()) link_joints_[std::size_t(child)].push_back(int(j));
  }
  joint_state_.assign(nj, -1);
  joint_rate_.assign(nj, 0.0);
  for (std::size_t j = 0; j < nj; ++j) {
    int root = int(j);
    while (model.joint_state_index[std::size_t(root)] < 0 &&
           model.joint_mimic_source[std::size_t(root)] >= 0)
      root = model.joint_mimic_source[std::size_t(root)];
    joint_state_[j] = model.joint_state_index[std::size_t(root)];
  }
  link_states_.assign(model.links.size(), {});
  link_joint_col_.assign(model.links.size(), {});
  for (std::size_t l = 0; l < model.links.size(); ++l)
    for (const int j : link_joints_[l]) {
      const int s = joint_state_[std::size_t(j)];
      auto& states = link_states_[l];
      auto it = std::find(states.begin(), states.end(), s);
      if (s >= 0 && it == states.end()) {
        states.push_back(s);
        it = states.end() - 1;
      }
      link_joint_col_[l].push_back(s < 0 ? -1 : int(it - states.begin()));
    }
  poses_.assign(model.links.size(), Rigid3d::Identity());
  joint_frames_.assign(nj, Rigid3d::Identity());
  axes_.assign(nj, Vec3d::Zero());
}

bool KinematicsJacobian::Matches(const double* state) const {
  return valid_ && std::memcmp(state, state_.data(), state_.size() * sizeof(double)) == 0;
}

void KinematicsJacobian::Update(const double* state) {
  const kinematics::RoverModel& m = *model_;
  const int n = m.num_states();
  state_.assign(state, state + n);
  kinematics::ForwardKinematics(m, state, &poses_);
  for (std::size_t j = 0; j < m.joints.size(); ++j) {
    joint_frames_[j] = poses_[std::size_t(m.joint_parent_link[j])] * m.joints[j].parent_from_joint;
    axes_[j] = joint_frames_[j].R * m.joints[j].axis;
    const int s = joint_state_[j];
    if (!m.joints[j].movable() || s < 0) {
      joint_rate_[j] = 0;
    } else if (m.joint_state_index[j] >= 0) {
      joint_rate_[j] = 1;
    } else {
      // A mimic: differentiate its value with respect to the state it follows.
      using Jet = ceres::Jet<double, 1>;
      std::vector<Jet> x(static_cast<std::size_t>(n), Jet(0.0));
      for (int i = 0; i < n; ++i) x[std::size_t(i)] = Jet(state[i]);
      x[std::size_t(s)].v[0] = 1;
      joint_rate_[j] = kinematics::JointValue(m, int(j), x.data()).v[0];
    }
  }
  valid_ = true;
}

Vec3d KinematicsJacobian::JointDerivative(int joint, const Vec3d& p_in_mount) const {
  const std::size_t j = std::size_t(joint);
  if (model_->joints[j].type == JointType::kRevolute)
    return axes_[j].cross(p_in_mount - joint_frames_[j].t);
  if (model_->joints[j].type == JointType::kPrismatic) return axes_[j];
  return Vec3d::Zero();
}

void KinematicsJacobian::PointJacobian(int link, const Vec3d& p_in_mount, double* J) const {
  const int n = num_states();
  std::fill(J, J + 3 * n, 0.0);
  for (const int j : link_joints_[std::size_t(link)]) {
    const int s = joint_state_[std::size_t(j)];
    if (s < 0) continue;
    const Vec3d d = JointDerivative(j, p_in_mount) * joint_rate_[std::size_t(j)];
    for (int r = 0; r < 3; ++r) J[r * n + s] += d[r];
  }
}

void KinematicsJacobian::PointJacobianCompact(int link, const Vec3d& p_in_mount, double* J) const {
  const std::size_t l = std::size_t(link);
  const int k = int(link_states_[l].size());
  std::fill(J, J + 3 * k, 0.0);
  const auto& joints = link_joints_[l];
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const int c = link_joint_col_[l][i];
    if (c < 0) continue;
    const Vec3d d = JointDerivative(joints[i], p_in_mount) * joint_rate_[std::size_t(joints[i])];
    J[c] += d[0];
    J[k + c] += d[1];
    J[2 * k + c] += d[2];
  }
}

}  // namespace optikin::estimate
