#include "optikin/kinematics/rover_model.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "optikin/kinematics/tag_family.h"

namespace optikin::kinematics {

Vec3d AngleAxisFromRotation(const Mat3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.axis() * aa.angle();
}

int RoverModel::LinkIndex(const std::string& n) const {
  for (std::size_t i = 0; i < links.size(); ++i)
    if (links[i].name == n) return int(i);
  return -1;
}

int RoverModel::JointIndex(const std::string& n) const {
  for (std::size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == n) return int(i);
  return -1;
}

int RoverModel::StateIndex(const std::string& n) const {
  for (std::size_t i = 0; i < state_names.size(); ++i)
    if (state_names[i] == n) return int(i);
  return -1;
}

std::string RoverModel::Finalize() {
  if (links.empty() || links[0].name != "mount") return "the first link must be `mount`";
  for (std::size_t i = 0; i < links.size(); ++i)
    for (std::size_t k = 0; k < i; ++k)
      if (links[i].name == links[k].name) return "link `" + links[i].name + "` is defined twice";
  joint_child_link.assign(joints.size(), -1);
  joint_parent_link.assign(joints.size(), -1);
  joint_state_index.assign(joints.size(), -1);
  joint_mimic_source.assign(joints.size(), -1);
  std::vector<int> parent_joint_of_link(links.size(), -1);
  for (std::size_t j = 0; j < joints.size(); ++j) {
    const Joint& jt = joints[j];
    const std::string who = "joint `" + jt.name + "`";
    if (JointIndex(jt.name) != int(j)) return who + " is defined twice";
    const int p = LinkIndex(jt.parent), c = LinkIndex(jt.child);
    if (p < 0) return who + ": unknown parent link `" + jt.parent + "`";
    if (c < 0) return who + ": unknown child link `" + jt.child + "`";
    if (c == 0) return who + ": `mount` cannot be a child";
    if (parent_joint_of_link[c] >= 0)
      return who + ": link `" + jt.child + "` already has a parent joint";
    // Parents before children: the parent link must already be placed.
    if (p != 0 && parent_joint_of_link[p] < 0)
      return who + ": its parent link `" + jt.parent + "` must be the child of an earlier joint";
    parent_joint_of_link[c] = int(j);
    joint_parent_link[j] = p;
    joint_child_link[j] = c;
    if (jt.movable()) {
      const double n = jt.axis.norm();
      if (!(std::abs(n - 1.0) < 1e-9)) return who + ": the axis must be a unit vector";
      if (!(jt.lower <= jt.upper)) return who + ": lower limit above the upper limit";
      if (!std::isfinite(jt.zero_offset)) return who + ": zero_offset must be finite";
    }
  }
  // Tags: a family libapriltag decodes, an id it has, and each id once on the rover (a
  // measurement names its tag by id alone; two tags of one id could not be told apart).
  std::map<int, std::string> link_of_tag_id;
  for (const Link& link : links) {
    for (const AprilTagMarker& t : link.tags) {
      const std::string who = "link `" + link.name + "`: tag " + std::to_string(t.id);
      const TagFamilyLayout* f = FindTagFamily(t.family);
      if (!f) return who + ": unknown family `" + t.family + "` (known: " + TagFamilyNames() + ")";
      if (t.id < 0 || t.id >= f->num_codes)
        return who + ": " + t.family + " has ids 0 to " + std::to_string(f->num_codes - 1);
      if (!(t.size > 0) || !std::isfinite(t.size)) return who + ": size must be positive";
      const auto [it, added] = link_of_tag_id.emplace(t.id, link.name);
      if (!added)
        return who + ": the id is used twice (also on link `" + it->second +
               "`); tag ids must be unique across the rover, whatever their family";
    }
  }
  for (std::size_t i = 1; i < links.size(); ++i)
    if (parent_joint_of_link[i] < 0)
      return "link `" + links[i].name + "` is not the child of any joint";
  for (std::size_t j = 0; j < joints.size(); ++j) {
    const Joint& jt = joints[j];
    if (!jt.mimic) continue;
    const std::string who = "joint `" + jt.name + "`";
    if (jt.ackermann) return who + ": a joint is an Ackermann or a linear mimic, not both";
    if (!jt.movable()) return who + ": a mimic joint must be revolute or prismatic";
    const int src = JointIndex(jt.mimic->source);
    if (src < 0) return who + ": unknown mimic source joint `" + jt.mimic->source + "`";
    if (joints[src].is_mimic()) return who + ": its mimic source must not itself be a mimic";
    if (!joints[src].movable()) return who + ": its mimic source must be movable";
    if (src > int(j)) return who + ": its mimic source must come before it";
    if (!(std::abs(jt.mimic->multiplier) > 1e-12) || !std::isfinite(jt.mimic->multiplier))
      return who + ": the mimic's multiplier must be a non-zero number";
    if (!std::isfinite(jt.mimic->offset)) return who + ": the mimic's offset must be finite";
    joint_mimic_source[j] = src;
  }
  for (std::size_t j = 0; j < joints.size(); ++j) {
    const Joint& jt = joints[j];
    if (!jt.ackermann) continue;
    const std::string who = "joint `" + jt.name + "`";
    if (jt.type != JointType::kRevolute) return who + ": an Ackermann joint must be revolute";
    const int src = JointIndex(jt.ackermann->source);
    if (src < 0) return who + ": unknown Ackermann source joint `" + jt.ackermann->source + "`";
    if (joints[src].is_mimic()) return who + ": its Ackermann source must not itself be a mimic";
    if (src > int(j)) return who + ": its Ackermann source must come before it";
    if (!(std::abs(jt.ackermann->icr_y) > 1e-6) || !std::isfinite(jt.ackermann->icr_y))
      return who + ": icr_y must be a non-zero distance";
    joint_mimic_source[j] = src;
  }
  for (std::size_t s = 0; s < state_names.size(); ++s) {
    const int j = JointIndex(state_names[s]);
    if (j < 0) return "state `" + state_names[s] + "` names no joint";
    if (!joints[j].movable()) return "state `" + state_names[s] + "` names a fixed joint";
    if (joints[j].is_mimic()) return "state `" + state_names[s] + "` names a mimic joint";
    if (joint_state_index[j] >= 0) return "state `" + state_names[s] + "` is listed twice";
    joint_state_index[j] = int(s);
  }
  for (std::size_t j = 0; j < joints.size(); ++j) {
    if (joints[j].movable() && !joints[j].is_mimic() && joint_state_index[j] < 0)
      return "joint `" + joints[j].name + "` is movable but not in the state list";
  }
  return "";
}

double ParentTurnAboutAxis(const RoverModel& model, int j, const Rigid3d& parent_before,
                           const Rigid3d& parent_after) {
  const Joint& joint = model.joints[std::size_t(j)];
  const Vec3d axis = parent_after.R * joint.parent_from_joint.R * joint.axis;
  const double turn =
      AngleAxisFromRotation(Mat3d(parent_after.R * parent_before.R.transpose())).dot(axis);
  return std::abs(turn) > 1e-12 ? turn : 0.0;
}

}  // namespace optikin::kinematics
