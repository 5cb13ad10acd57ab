#include "optikin/io/urdf_import.h"

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>

#include "optikin/core/error.h"
#include "rover_yaml.h"
#include "text.h"
#include "yaml_util.h"

namespace optikin::io {

namespace {

using internal::AsDouble;
using internal::AsString;
using internal::At;
using internal::OnlyKeys;
using internal::Require;
using internal::YamlCtx;

// liburdfdom reports what is wrong through console_bridge and returns null: its messages are
// collected here for the error (console_bridge's handler is process-wide, hence the lock).
class CollectMessages : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN)
      messages += (messages.empty() ? "" : "; ") + text;
  }
  std::string messages;
};

urdf::ModelInterfaceSharedPtr ParseUrdf(const std::string& xml, const std::string& name) {
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  CollectMessages collect;
  console_bridge::OutputHandler* before = console_bridge::getOutputHandler();
  console_bridge::useOutputHandler(&collect);
  urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(xml);
  console_bridge::useOutputHandler(before);
  if (!model)
    throw InputError(name, "",
                     "not a URDF liburdfdom can read" +
                         (collect.messages.empty() ? std::string() : ": " + collect.messages));
  return model;
}

kinematics::Rigid3d FromUrdf(const urdf::Pose& p) {
  kinematics::Rigid3d r;
  r.t = Vec3d(p.position.x, p.position.y, p.position.z);
  r.R = Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z)
            .normalized()
            .toRotationMatrix();
  return r;
}

struct Context {
  const std::string& urdf_name;
  const urdf::ModelInterface* model;
  UrdfImport* out;
  std::map<std::string, std::string> link_name;  // URDF name -> the rover's ("mount" for the root)
};

// A visual's colour (URDF colours are floats: rounded to 6 digits, so 0.55 stays 0.55).
std::array<double, 3> Colour(const urdf::Visual& v) {
  if (!v.material) return {0.5, 0.5, 0.5};
  const urdf::Color& col = v.material->color;
  auto channel = [](float level) {
    return std::clamp(std::round(double(level) * 1e6) / 1e6, 0.0, 1.0);
  };
  return {channel(col.r), channel(col.g), channel(col.b)};
}

void AddLink(const urdf::Link& ul, const std::string& name, Context* c) {
  kinematics::Link link;
  link.name = name;
  for (const urdf::VisualSharedPtr& v : ul.visual_array) {
    if (!v || !v->geometry) continue;
    const std::string who = c->urdf_name + ": link '" + ul.name + "'";
    switch (v->geometry->type) {
      case urdf::Geometry::BOX: {
        const auto& box = static_cast<const urdf::Box&>(*v->geometry);
        kinematics::Box b;
        b.size = Vec3d(box.dim.x, box.dim.y, box.dim.z);
        b.link_from_box = FromUrdf(v->origin);
        b.rgb = Colour(*v);
        if (b.size.minCoeff() > 0)
          link.boxes.push_back(b);
        else
          c->out->warnings.push_back(who + ": a box with an edge of no length, left out");
        break;
      }
      case urdf::Geometry::CYLINDER: {
        const auto& cyl = static_cast<const urdf::Cylinder&>(*v->geometry);
        kinematics::Cylinder k;
        k.radius = cyl.radius;
        k.length = cyl.length;
        k.link_from_cylinder = FromUrdf(v->origin);
        k.rgb = Colour(*v);
        if (k.radius > 0 && k.length > 0)
          link.cylinders.push_back(k);
        else
          c->out->warnings.push_back(who + ": a cylinder of no radius or length, left out");
        break;
      }
      case urdf::Geometry::SPHERE: {
        const auto& sph = static_cast<const urdf::Sphere&>(*v->geometry);
        kinematics::Sphere k;
        k.radius = sph.radius;
        k.p_in_link = FromUrdf(v->origin).t;
        k.rgb = Colour(*v);
        if (k.radius > 0)
          link.spheres.push_back(k);
        else
          c->out->warnings.push_back(who + ": a sphere of no radius, left out");
        break;
      }
      case urdf::Geometry::MESH:
        c->out->warnings.push_back(who + ": mesh '" +
                                   static_cast<const urdf::Mesh&>(*v->geometry).filename +
                                   "', not drawn or occluding");
        break;
    }
  }
  c->out->rover.links.push_back(link);
}

void AddJoint(const urdf::Joint& uj, Context* c) {
  kinematics::Joint j;
  j.name = uj.name;
  const std::string who = c->urdf_name + ": joint '" + uj.name + "'";
  switch (uj.type) {
    case urdf::Joint::REVOLUTE:
    case urdf::Joint::CONTINUOUS:
      j.type = kinematics::JointType::kRevolute;
      break;
    case urdf::Joint::PRISMATIC:
      j.type = kinematics::JointType::kPrismatic;
      break;
    case urdf::Joint::FIXED:
      j.type = kinematics::JointType::kFixed;
      break;
    default:
      throw InputError(c->urdf_name, "joint '" + uj.name + "'",
                       "a floating or planar joint: optikin's joints are revolute, continuous, "
                       "prismatic or fixed");
  }
  j.parent = c->link_name.at(uj.parent_link_name);
  j.child = c->link_name.at(uj.child_link_name);
  j.parent_from_joint = FromUrdf(uj.parent_to_joint_origin_transform);
  if (j.movable()) {
    const Vec3d axis(uj.axis.x, uj.axis.y, uj.axis.z);
    if (!(axis.norm() > 1e-9))
      throw InputError(c->urdf_name, "joint '" + uj.name + "' axis", "a zero axis");
    j.axis = axis.normalized();
  }
  if (uj.type != urdf::Joint::CONTINUOUS && j.movable() && uj.limits &&
      uj.limits->lower < uj.limits->upper) {
    j.lower = uj.limits->lower;
    j.upper = uj.limits->upper;
  }
  if (uj.mimic && !uj.mimic->joint_name.empty()) {
    if (!j.movable())
      c->out->warnings.push_back(who + ": a fixed joint's mimic, ignored");
    else
      j.mimic =
          kinematics::LinearMimic{uj.mimic->joint_name, uj.mimic->multiplier, uj.mimic->offset};
  }
  c->out->rover.joints.push_back(j);
}

// Parents before children, as the rover model wants: depth first from the root, each link's
// child joints in the URDF's order.
void Walk(const urdf::Link& ul, Context* c) {
  for (const urdf::JointSharedPtr& uj : ul.child_joints) {
    const urdf::LinkConstSharedPtr child = uj ? c->model->getLink(uj->child_link_name) : nullptr;
    if (!child) continue;  // (liburdfdom refuses a joint to a missing link before this)
    c->link_name[child->name] = child->name;
    AddJoint(*uj, c);
    AddLink(*child, child->name, c);
    Walk(*child, c);
  }
}

UrdfImport ImportUnguarded(const std::string& urdf_xml, const std::string& urdf_name,
                           const std::string& markers_yaml, const std::string& markers_name,
                           const std::string& base_dir) {
  const urdf::ModelInterfaceSharedPtr model = ParseUrdf(urdf_xml, urdf_name);
  const YamlCtx ctx{markers_name};
  const YAML::Node root = internal::LoadYaml(markers_yaml, markers_name);
  OnlyKeys(ctx, root, "", {"name", "camera", "camera_link", "state", "links", "joints"});

  UrdfImport out;
  kinematics::RoverModel& rover = out.rover;
  rover.name = root["name"] ? AsString(ctx, root["name"], "name") : model->getName();
  rover.camera_file = internal::CameraPath(ctx, root, base_dir);

  const urdf::LinkConstSharedPtr urdf_root = model->getRoot();
  if (!urdf_root) throw InputError(urdf_name, "", "no root link");
  Context c{urdf_name, model.get(), &out, {}};
  c.link_name[urdf_root->name] = "mount";
  if (model->getLink("mount") && urdf_root->name != "mount")
    throw InputError(urdf_name, "link 'mount'",
                     "the root link becomes `mount`: another link may not have that name");
  AddLink(*urdf_root, "mount", &c);
  Walk(*urdf_root, &c);

  // The camera: its link fixed to the root, its frame the camera's (x right, y down in the
  // image, z along the optical axis: a URDF's *_optical_frame).
  const std::string cam_link =
      AsString(ctx, Require(ctx, root, "", {"camera_link"}), "camera_link");
  urdf::LinkConstSharedPtr l = model->getLink(cam_link);
  if (!l)
    throw InputError(markers_name, At("camera_link", root["camera_link"]),
                     "no link '" + cam_link + "' in " + urdf_name);
  kinematics::Rigid3d mount_from_cam;
  for (; l != urdf_root; l = l->getParent()) {
    const urdf::JointSharedPtr& pj = l->parent_joint;
    if (!pj) break;
    if (pj->type != urdf::Joint::FIXED)
      throw InputError(markers_name, At("camera_link", root["camera_link"]),
                       "link '" + cam_link + "' moves with joint '" + pj->name +
                           "': the camera must be fixed to the root link '" + urdf_root->name +
                           "'");
    mount_from_cam = FromUrdf(pj->parent_to_joint_origin_transform) * mount_from_cam;
  }
  rover.cam_from_mount = mount_from_cam.Inverse();

  // Joints: optikin's extensions (Ackermann geometry, a zero offset) by name.
  if (const YAML::Node js = root["joints"]) {
    if (!js.IsMap())
      throw InputError(markers_name, At("joints", js), "expected a map by joint name");
    for (const auto& kv : js) {
      const std::string name = kv.first.as<std::string>();
      const std::string at = "joints." + name;
      const int j = rover.JointIndex(name);
      if (j < 0)
        throw InputError(markers_name, At(at, kv.first), "no joint '" + name + "' in " + urdf_name);
      OnlyKeys(ctx, kv.second, at, {"zero_offset", "ackermann"});
      kinematics::Joint& joint = rover.joints[std::size_t(j)];
      if (kv.second["zero_offset"])
        joint.zero_offset = AsDouble(ctx, kv.second["zero_offset"], at + ".zero_offset");
      if (const YAML::Node a = kv.second["ackermann"]) {
        const kinematics::AckermannMimic m = internal::ReadAckermann(ctx, a, at + ".ackermann");
        if (joint.mimic)
          out.warnings.push_back(markers_name + ": joint '" + name +
                                 "': its URDF <mimic> replaced by the Ackermann geometry");
        joint.mimic.reset();
        joint.ackermann = m;
      }
    }
  }

  // Markers on links, by the URDF's link names.
  if (const YAML::Node ls = root["links"]) {
    if (!ls.IsMap()) throw InputError(markers_name, At("links", ls), "expected a map by link name");
    for (const auto& kv : ls) {
      const std::string name = kv.first.as<std::string>();
      const std::string at = "links." + name;
      const auto it = c.link_name.find(name);
      if (it == c.link_name.end())
        throw InputError(markers_name, At(at, kv.first), "no link '" + name + "' in " + urdf_name);
      OnlyKeys(ctx, kv.second, at,
               {"boxes", "cylinders", "spheres", "tags", "colour_markers", "wheel",
                "correction_markers"});
      kinematics::Link& link = rover.links[std::size_t(rover.LinkIndex(it->second))];
      internal::ReadLinkContents(ctx, kv.second, at, &link);
      // A wheel's own URDF cylinder is the wheel the markers file describes: drawn once, as a
      // wheel with its tread.
      if (link.wheel) {
        for (std::size_t k = 0; k < link.cylinders.size(); ++k)
          out.warnings.push_back(urdf_name + ": link '" + name +
                                 "': a cylinder visual, taken as the wheel the markers file "
                                 "gives (drawn once, with its tread)");
        link.cylinders.clear();
      }
    }
  }

  // The state: as the markers file lists it, else every movable joint that is not a mimic, in
  // the order walked.
  if (const YAML::Node st = root["state"]) {
    if (!st.IsSequence())
      throw InputError(markers_name, At("state", st), "expected a list of joint names");
    for (std::size_t i = 0; i < st.size(); ++i)
      rover.state_names.push_back(AsString(ctx, st[i], "state[" + std::to_string(i) + "]"));
  } else {
    for (const kinematics::Joint& j : rover.joints)
      if (j.movable() && !j.is_mimic()) rover.state_names.push_back(j.name);
  }
  const std::string problem = rover.Finalize();
  if (!problem.empty()) throw InputError(markers_name + " (with " + urdf_name + ")", "", problem);
  return out;
}

}  // namespace

UrdfImport ImportUrdfFromStrings(const std::string& urdf_xml, const std::string& urdf_name,
                                 const std::string& markers_yaml, const std::string& markers_name,
                                 const std::string& base_dir) {
  return internal::GuardYaml(markers_name, [&] {
    return ImportUnguarded(urdf_xml, urdf_name, markers_yaml, markers_name, base_dir);
  });
}

UrdfImport ImportUrdf(const std::string& urdf_path, const std::string& markers_path) {
  const std::string dir = std::filesystem::path(markers_path).parent_path().string();
  return ImportUrdfFromStrings(internal::ReadFile(urdf_path), urdf_path,
                               internal::ReadFile(markers_path), markers_path,
                               dir.empty() ? "." : dir);
}

}  // namespace optikin::io
