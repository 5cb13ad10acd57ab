// Forward kinematics with its derivatives: the pose of every link for a state, and the Jacobian
// of a point carried by a link with respect to the state vector (the geometric Jacobian: for
// each joint between the mount and the link, w x (p - o) for a revolute joint, w for a
// prismatic one, times d q_joint / d state for Ackermann mimics). Frames: docs/conventions.md.
#pragma once

#include <vector>

#include "optikin/kinematics/rover_model.h"

namespace optikin::estimate {

// The most state joints the estimators handle (their per-point Jacobians live on the stack).
constexpr int kMaxStates = 32;
// A 3 x num_states Jacobian without heap allocation.
using PointJacobianMatrix =
    Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor, 3, kMaxStates>;

class KinematicsJacobian {
 public:
  // Throws UnsupportedError for a rover of more than kMaxStates state joints.
  explicit KinematicsJacobian(const kinematics::RoverModel& model);

  // Recomputes every pose and joint axis for `state` (model.num_states() values).
  void Update(const double* state);
  // True when the last Update was for exactly these values.
  bool Matches(const double* state) const;

  const kinematics::RoverModel& model() const { return *model_; }
  int num_states() const { return model_->num_states(); }
  const std::vector<double>& state() const { return state_; }
  const kinematics::Rigid3d& mount_from_link(int link) const { return poses_[std::size_t(link)]; }
  const std::vector<kinematics::Rigid3d>& poses() const { return poses_; }
  // The joint's frame on its parent (before the joint's own motion), in the mount frame.
  const kinematics::Rigid3d& mount_from_joint(int joint) const {
    return joint_frames_[std::size_t(joint)];
  }
  // The joint's axis in the mount frame.
  const Vec3d& axis_in_mount(int joint) const { return axes_[std::size_t(joint)]; }

  // d p_in_mount / d state for a point p_in_mount rigidly attached to `link`, written to
  // J (3 x num_states, row-major: J[r * num_states + c]). Every entry is written.
  void PointJacobian(int link, const Vec3d& p_in_mount, double* J) const;

  // The states a link's pose depends on (each once, in chain order).
  const std::vector<int>& link_states(int link) const { return link_states_[std::size_t(link)]; }
  // PointJacobian restricted to link_states(link): 3 x k, row-major (J[r * k + c]).
  void PointJacobianCompact(int link, const Vec3d& p_in_mount, double* J) const;

  // Derivative of a point on `link` with respect to one joint's value, in the mount frame.
  Vec3d JointDerivative(int joint, const Vec3d& p_in_mount) const;

 private:
  const kinematics::RoverModel* model_;
  std::vector<double> state_;
  bool valid_ = false;
  std::vector<kinematics::Rigid3d> poses_, joint_frames_;
  std::vector<Vec3d> axes_;
  std::vector<std::vector<int>> link_joints_;     // movable joints from the mount to each link
  std::vector<std::vector<int>> link_states_;     // the states those joints depend on
  std::vector<std::vector<int>> link_joint_col_;  // per link joint: its column in link_states_
  std::vector<int> joint_state_;                  // the state a joint's value depends on, or -1
  std::vector<double> joint_rate_;                // d q_joint / d state[joint_state_]
};

}  // namespace optikin::estimate
