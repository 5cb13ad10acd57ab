// The rover as a kinematic tree: links joined by revolute, prismatic or fixed joints, and what
// each link carries (AprilTags, colour markers, wheel cylinders with correction markers, bodies
// to render). Frames, units and names follow docs/conventions.md; the file format that describes
// it is docs/rover-model.md (read by optikin/io/rover_io.h).
#pragma once

#include <array>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "optikin/kinematics/rigid.h"

namespace optikin::kinematics {

enum class JointType { kFixed, kRevolute, kPrismatic };

// A joint whose value follows a steering joint by Ackermann geometry: the wheel at x = wheel_x on
// the steering joint's axle turns about its own kingpin so that its rolling direction is
// perpendicular to the line to the instantaneous centre of rotation, which lies on the line
// y = icr_y of the axle frame. tan(delta_w) = icr_y tan(delta) / (icr_y - wheel_x tan(delta)).
struct AckermannMimic {
  std::string source;  // name of the steering joint it follows
  double icr_y = 0;    // [m], signed, in the source joint's parent (axle) frame; never 0
  double wheel_x = 0;  // [m], the kingpin's x in that frame (left wheel negative)
};

// A joint that follows another linearly, as a URDF <mimic>: value = multiplier x the source's
// physical value + offset (a rocker-bogie's differential: the right rocker = -1 x the left).
struct LinearMimic {
  std::string source;     // name of the joint it follows
  double multiplier = 1;  // non-zero
  double offset = 0;      // [rad] or [m]
};

struct Joint {
  std::string name;
  JointType type = JointType::kFixed;
  std::string parent, child;    // link names
  Rigid3d parent_from_joint;    // the joint frame on its parent link (child frame at q = 0)
  Vec3d axis = Vec3d::UnitZ();  // unit axis in the joint frame
  double lower = -std::numeric_limits<double>::infinity();  // [rad] or [m]
  double upper = std::numeric_limits<double>::infinity();
  double zero_offset = 0;  // physical value = state value + zero_offset
  std::optional<AckermannMimic> ackermann;
  std::optional<LinearMimic> mimic;  // (not both)
  bool is_mimic() const { return ackermann.has_value() || mimic.has_value(); }

  bool movable() const { return type != JointType::kFixed; }
};

// A square AprilTag on a link. The tag frame: origin at the tag centre, x to the right and y up as
// the tag is printed (its upright view), z out of the printed face.
struct AprilTagMarker {
  std::string family = "tag36h11";
  int id = 0;
  // Edge length [m] of the border square libapriltag detects (its tag size): the black square
  // of a classic family, the white square inside the black ring of a standard or circle one
  // (kinematics/tag_family.h).
  double size = 0;
  Rigid3d link_from_tag;
};

// A flat round mono-colour marker (the poster's marker pairs).
struct ColourMarker {
  std::string name;
  Vec3d p_in_link = Vec3d::Zero();        // centre
  Vec3d normal_in_link = Vec3d::UnitZ();  // unit normal of the marker's face
  double radius = 0;                      // [m]
  std::array<double, 3> rgb = {1, 0, 0};  // linear colour in [0, 1]
};

// A wheel's rolling surface: a cylinder about the wheel frame's x axis, centred on its origin.
struct WheelCylinder {
  double radius = 0;          // [m] to the tread surface
  double width = 0;           // [m] along x
  int grousers = 0;           // raised bars across the tread (texture, 0 = none)
  double tread_scale = 0.01;  // characteristic size of the tread texture [m]
};

// A white correction marker on the tread: a patch centred at wheel angle `angle` (measured from
// the wheel frame's +z towards +y about -x, i.e. the direction the tread moves when driving), once
// per revolution.
struct CorrectionMarker {
  double angle = 0;   // [rad]
  double length = 0;  // [m] along the tread
  double width = 0;   // [m] across the tread
};

// A box drawn by the renderer (axle beams, linkages, the body): centred at its pose's origin.
struct Box {
  Rigid3d link_from_box;
  Vec3d size = Vec3d::Zero();  // [m], full edge lengths along the box's x, y, z
  std::array<double, 3> rgb = {0.5, 0.5, 0.5};
};

// A capped cylinder drawn by the renderer, about its pose's z axis (URDF's convention) and
// centred on its pose's origin: an arm, a mast, an actuator. Not a wheel (WheelCylinder).
struct Cylinder {
  Rigid3d link_from_cylinder;
  double radius = 0;  // [m]
  double length = 0;  // [m] along z
  std::array<double, 3> rgb = {0.5, 0.5, 0.5};
};

// A sphere drawn by the renderer.
struct Sphere {
  Vec3d p_in_link = Vec3d::Zero();  // centre
  double radius = 0;                // [m]
  std::array<double, 3> rgb = {0.5, 0.5, 0.5};
};

struct Link {
  std::string name;
  std::vector<AprilTagMarker> tags;
  std::vector<ColourMarker> colour_markers;
  std::optional<WheelCylinder> wheel;
  std::vector<CorrectionMarker> correction_markers;
  // The shapes drawn (and hiding what lies behind them): boxes, cylinders, spheres.
  std::vector<Box> boxes;
  std::vector<Cylinder> cylinders;
  std::vector<Sphere> spheres;
};

struct RoverModel {
  std::string name;
  std::string camera_file;  // the camera calibration file, as a path usable from the cwd
  Rigid3d cam_from_mount;
  std::vector<Link> links;    // links[0] is "mount"
  std::vector<Joint> joints;  // parents before children
  // The state vector: the movable joints that are not mimics, in this order.
  std::vector<std::string> state_names;

  // Derived by Finalize(); used by forward kinematics.
  std::vector<int> joint_child_link;    // link index of each joint's child
  std::vector<int> joint_parent_link;   // link index of each joint's parent
  std::vector<int> joint_state_index;   // state index of each joint, -1 for fixed or mimic
  std::vector<int> joint_mimic_source;  // joint index of the mimic's source, -1 otherwise

  int num_states() const { return int(state_names.size()); }
  int LinkIndex(const std::string& name) const;   // -1 when absent
  int JointIndex(const std::string& name) const;  // -1 when absent
  int StateIndex(const std::string& name) const;  // -1 when absent

  // Checks the tree and fills the derived indices. Returns "" when valid, else what is wrong
  // (naming the joint or link). The io reader turns that into an error naming the file.
  std::string Finalize();
};

// How far joint j's parent link turned about the joint's axis between two of its poses (mount
// frame) [rad, in the joint's sense]: a wheel turns in the world by its rolling alone, so its
// joint angle loses what its bogie or rocker pitched about the axle. 0 below 1e-12.
double ParentTurnAboutAxis(const RoverModel& model, int j, const Rigid3d& parent_before,
                           const Rigid3d& parent_after);

// Physical value of joint j (state + zero offset, or the Ackermann or linear function of its
// source's physical value, + its own zero offset).
template <typename T>
T JointValue(const RoverModel& model, int j, const T* state) {
  const Joint& joint = model.joints[j];
  const int s = model.joint_state_index[j];
  if (s >= 0) return state[s] + T(joint.zero_offset);
  const int src = model.joint_mimic_source[j];
  if (src < 0) return T(0);
  using std::atan;
  using std::cos;
  using std::sin;
  const T delta = JointValue(model, src, state);
  if (joint.mimic)
    return T(joint.mimic->multiplier) * delta + T(joint.mimic->offset) + T(joint.zero_offset);
  const AckermannMimic& a = *joint.ackermann;
  // tan(dw) = yc sin / (yc cos - xw sin), written so the denominator stays positive.
  const T num = T(a.icr_y) * sin(delta);
  const T den = T(a.icr_y) * cos(delta) - T(a.wheel_x) * sin(delta);
  return atan(num / den) + T(joint.zero_offset);
}

// mount_from_link for every link, from the state vector (model.num_states() values).
template <typename T>
void ForwardKinematics(const RoverModel& model, const T* state, std::vector<Rigid3<T>>* poses) {
  poses->assign(model.links.size(), Rigid3<T>::Identity());
  for (std::size_t j = 0; j < model.joints.size(); ++j) {
    const Joint& joint = model.joints[j];
    Rigid3<T> joint_from_child;
    if (joint.movable()) {
      const T q = JointValue(model, int(j), state);
      if (joint.type == JointType::kRevolute) {
        joint_from_child.R = RotationAboutAxis(joint.axis, q);
      } else {
        joint_from_child.t = joint.axis.cast<T>() * q;
      }
    }
    (*poses)[model.joint_child_link[j]] =
        (*poses)[model.joint_parent_link[j]] * joint.parent_from_joint.Cast<T>() * joint_from_child;
  }
}

}  // namespace optikin::kinematics
