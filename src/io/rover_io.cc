#include "optikin/io/rover_io.h"

#include <cmath>
#include <filesystem>

#include "optikin/core/error.h"
#include "optikin/io/camera_io.h"
#include "optikin/kinematics/tag_family.h"
#include "rover_yaml.h"
#include "text.h"
#include "yaml_util.h"

namespace optikin::io {

using kinematics::RoverModel;

namespace internal {

namespace {
using internal::AsDouble;
using internal::AsDoubleList;
using internal::AsDoubleListOfSize;
using internal::AsInt;
using internal::AsString;
using internal::At;
using internal::Require;
using internal::YamlCtx;

}  // namespace

// Refuses keys the format does not have, so a typo in a hand-edited file is an error, not a
// silently ignored setting.
void OnlyKeys(const YamlCtx& ctx, const YAML::Node& map, const std::string& where,
              std::initializer_list<const char*> allowed) {
  if (!map.IsMap()) throw InputError(ctx.file, At(where, map), "expected a map");
  for (const auto& kv : map) {
    const std::string k = kv.first.as<std::string>();
    bool ok = false;
    for (const char* a : allowed) ok = ok || k == a;
    if (!ok) {
      std::string list;
      for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
      throw InputError(ctx.file, At(where.empty() ? k : where + "." + k, kv.first),
                       "unknown key `" + k + "` (expected one of: " + list + ")");
    }
  }
}

Vec3d AsVec3(const YamlCtx& ctx, const YAML::Node& n, const std::string& key, const char* what) {
  const auto v = AsDoubleListOfSize(ctx, n, key, 3, what);
  return Vec3d(v[0], v[1], v[2]);
}

std::array<double, 3> AsRgb(const YamlCtx& ctx, const YAML::Node& n, const std::string& key) {
  const Vec3d c = AsVec3(ctx, n, key, "r, g, b");
  for (int i = 0; i < 3; ++i)
    if (!(c[i] >= 0 && c[i] <= 1))
      throw InputError(ctx.file, At(key, n), "colour channels must lie in [0, 1]");
  return {c[0], c[1], c[2]};
}

double AsPositive(const YamlCtx& ctx, const YAML::Node& n, const std::string& key) {
  const double v = AsDouble(ctx, n, key);
  if (!(v > 0)) throw InputError(ctx.file, At(key, n), "expected a positive length [m]");
  return v;
}

kinematics::Rigid3d AsPose(const YamlCtx& ctx, const YAML::Node& n, const std::string& key) {
  OnlyKeys(ctx, n, key, {"translation", "rotation", "rotation_deg"});
  kinematics::Rigid3d pose;
  if (n["translation"])
    pose.t = AsVec3(ctx, n["translation"], key + ".translation", "x, y, z in m");
  if (n["rotation"] && n["rotation_deg"])
    throw InputError(ctx.file, At(key, n), "give `rotation` (rad) or `rotation_deg`, not both");
  if (n["rotation"]) {
    pose.R = kinematics::RotationFromAngleAxis(
        AsVec3(ctx, n["rotation"], key + ".rotation", "angle-axis in rad"));
  } else if (n["rotation_deg"]) {
    pose.R = kinematics::RotationFromAngleAxis(
        Vec3d(AsVec3(ctx, n["rotation_deg"], key + ".rotation_deg", "angle-axis in degrees") *
              (kPi / 180.0)));
  }
  return pose;
}

Vec3d AsUnitVector(const YamlCtx& ctx, const YAML::Node& n, const std::string& key) {
  const Vec3d v = AsVec3(ctx, n, key, "x, y, z");
  const double norm = v.norm();
  if (!(norm > 1e-9)) throw InputError(ctx.file, At(key, n), "expected a non-zero direction");
  return v / norm;
}

template <typename F>
void ForEach(const YamlCtx& ctx, const YAML::Node& parent, const std::string& key,
             const std::string& where, F&& f) {
  const YAML::Node n = parent[key];
  if (!n) return;
  if (!n.IsSequence()) throw InputError(ctx.file, At(where + key, n), "expected a list");
  for (std::size_t i = 0; i < n.size(); ++i) f(n[i], where + key + "[" + std::to_string(i) + "]");
}

void ReadLinkContents(const YamlCtx& ctx, const YAML::Node& n, const std::string& where,
                      kinematics::Link* link_out) {
  kinematics::Link& link = *link_out;
  const std::string w = where + ".";
  ForEach(ctx, n, "boxes", w, [&](const YAML::Node& b, const std::string& at) {
    OnlyKeys(ctx, b, at, {"size", "pose", "rgb"});
    kinematics::Box box;
    box.size =
        AsVec3(ctx, Require(ctx, b, at, {"size"}), at + ".size", "x, y, z edge lengths in m");
    if (!(box.size.minCoeff() > 0))
      throw InputError(ctx.file, At(at + ".size", b["size"]), "edge lengths must be positive");
    if (b["pose"]) box.link_from_box = AsPose(ctx, b["pose"], at + ".pose");
    if (b["rgb"]) box.rgb = AsRgb(ctx, b["rgb"], at + ".rgb");
    link.boxes.push_back(box);
  });
  ForEach(ctx, n, "cylinders", w, [&](const YAML::Node& c, const std::string& at) {
    OnlyKeys(ctx, c, at, {"radius", "length", "pose", "rgb"});
    kinematics::Cylinder cyl;
    cyl.radius = AsPositive(ctx, Require(ctx, c, at, {"radius"}), at + ".radius");
    cyl.length = AsPositive(ctx, Require(ctx, c, at, {"length"}), at + ".length");
    if (c["pose"]) cyl.link_from_cylinder = AsPose(ctx, c["pose"], at + ".pose");
    if (c["rgb"]) cyl.rgb = AsRgb(ctx, c["rgb"], at + ".rgb");
    link.cylinders.push_back(cyl);
  });
  ForEach(ctx, n, "spheres", w, [&](const YAML::Node& c, const std::string& at) {
    OnlyKeys(ctx, c, at, {"radius", "position", "rgb"});
    kinematics::Sphere sph;
    sph.radius = AsPositive(ctx, Require(ctx, c, at, {"radius"}), at + ".radius");
    if (c["position"]) sph.p_in_link = AsVec3(ctx, c["position"], at + ".position", "x, y, z in m");
    if (c["rgb"]) sph.rgb = AsRgb(ctx, c["rgb"], at + ".rgb");
    link.spheres.push_back(sph);
  });
  ForEach(ctx, n, "tags", w, [&](const YAML::Node& t, const std::string& at) {
    OnlyKeys(ctx, t, at, {"family", "id", "size", "pose"});
    kinematics::AprilTagMarker tag;
    if (t["family"]) tag.family = AsString(ctx, t["family"], at + ".family");
    const kinematics::TagFamilyLayout* family = kinematics::FindTagFamily(tag.family);
    if (!family)
      throw InputError(ctx.file, At(at + ".family", t["family"]),
                       "unknown tag family '" + tag.family + "': expected one of libapriltag's " +
                           kinematics::TagFamilyNames());
    tag.id = AsInt(ctx, Require(ctx, t, at, {"id"}), at + ".id", 0, family->num_codes - 1);
    tag.size = AsPositive(ctx, Require(ctx, t, at, {"size"}), at + ".size");
    if (t["pose"]) tag.link_from_tag = AsPose(ctx, t["pose"], at + ".pose");
    link.tags.push_back(tag);
  });
  ForEach(ctx, n, "colour_markers", w, [&](const YAML::Node& m, const std::string& at) {
    OnlyKeys(ctx, m, at, {"name", "position", "normal", "radius", "rgb"});
    kinematics::ColourMarker cm;
    if (m["name"]) cm.name = AsString(ctx, m["name"], at + ".name");
    cm.p_in_link = AsVec3(ctx, Require(ctx, m, at, {"position"}), at + ".position", "x, y, z in m");
    if (m["normal"]) cm.normal_in_link = AsUnitVector(ctx, m["normal"], at + ".normal");
    cm.radius = AsPositive(ctx, Require(ctx, m, at, {"radius"}), at + ".radius");
    cm.rgb = AsRgb(ctx, Require(ctx, m, at, {"rgb"}), at + ".rgb");
    link.colour_markers.push_back(cm);
  });
  if (const YAML::Node wn = n["wheel"]) {
    const std::string at = w + "wheel";
    OnlyKeys(ctx, wn, at, {"radius", "width", "grousers", "tread_scale"});
    kinematics::WheelCylinder wc;
    wc.radius = AsPositive(ctx, Require(ctx, wn, at, {"radius"}), at + ".radius");
    wc.width = AsPositive(ctx, Require(ctx, wn, at, {"width"}), at + ".width");
    if (wn["grousers"]) wc.grousers = AsInt(ctx, wn["grousers"], at + ".grousers", 0, 1000);
    if (wn["tread_scale"]) wc.tread_scale = AsPositive(ctx, wn["tread_scale"], at + ".tread_scale");
    link.wheel = wc;
  }
  ForEach(ctx, n, "correction_markers", w, [&](const YAML::Node& c, const std::string& at) {
    OnlyKeys(ctx, c, at, {"angle", "length", "width"});
    if (!link.wheel)
      throw InputError(ctx.file, At(at, c), "correction markers need a `wheel` on the same link");
    kinematics::CorrectionMarker cm;
    cm.angle = AsDouble(ctx, Require(ctx, c, at, {"angle"}), at + ".angle");
    cm.length = AsPositive(ctx, Require(ctx, c, at, {"length"}), at + ".length");
    cm.width = AsPositive(ctx, Require(ctx, c, at, {"width"}), at + ".width");
    link.correction_markers.push_back(cm);
  });
}

kinematics::Link ReadLink(const YamlCtx& ctx, const YAML::Node& n, const std::string& where) {
  OnlyKeys(ctx, n, where,
           {"name", "boxes", "cylinders", "spheres", "tags", "colour_markers", "wheel",
            "correction_markers"});
  kinematics::Link link;
  link.name = AsString(ctx, Require(ctx, n, where, {"name"}), where + ".name");
  ReadLinkContents(ctx, n, where, &link);
  return link;
}

kinematics::AckermannMimic ReadAckermann(const YamlCtx& ctx, const YAML::Node& a,
                                         const std::string& at) {
  OnlyKeys(ctx, a, at, {"source", "icr_y", "wheel_x"});
  kinematics::AckermannMimic m;
  m.source = AsString(ctx, Require(ctx, a, at, {"source"}), at + ".source");
  m.icr_y = AsDouble(ctx, Require(ctx, a, at, {"icr_y"}), at + ".icr_y");
  m.wheel_x = AsDouble(ctx, Require(ctx, a, at, {"wheel_x"}), at + ".wheel_x");
  return m;
}

std::string CameraPath(const YamlCtx& ctx, const YAML::Node& root, const std::string& base_dir) {
  const std::string cam = AsString(ctx, Require(ctx, root, "", {"camera"}), "camera");
  const std::filesystem::path cam_path(cam);
  return cam_path.is_absolute()
             ? cam
             : (std::filesystem::path(base_dir) / cam_path).lexically_normal().string();
}

kinematics::Joint ReadJoint(const YamlCtx& ctx, const YAML::Node& n, const std::string& where) {
  OnlyKeys(ctx, n, where,
           {"name", "type", "parent", "child", "origin", "axis", "limits", "zero_offset",
            "ackermann", "mimic"});
  kinematics::Joint j;
  j.name = AsString(ctx, Require(ctx, n, where, {"name"}), where + ".name");
  const std::string type = AsString(ctx, Require(ctx, n, where, {"type"}), where + ".type");
  if (type == "revolute") {
    j.type = kinematics::JointType::kRevolute;
  } else if (type == "prismatic") {
    j.type = kinematics::JointType::kPrismatic;
  } else if (type == "fixed") {
    j.type = kinematics::JointType::kFixed;
  } else {
    throw InputError(ctx.file, At(where + ".type", n["type"]),
                     "unknown joint type '" + type + "': expected revolute, prismatic or fixed");
  }
  j.parent = AsString(ctx, Require(ctx, n, where, {"parent"}), where + ".parent");
  j.child = AsString(ctx, Require(ctx, n, where, {"child"}), where + ".child");
  if (n["origin"]) j.parent_from_joint = AsPose(ctx, n["origin"], where + ".origin");
  if (j.movable()) j.axis = AsUnitVector(ctx, Require(ctx, n, where, {"axis"}), where + ".axis");
  if (n["limits"]) {
    const auto l = AsDoubleListOfSize(ctx, n["limits"], where + ".limits", 2, "lower, upper");
    if (!(l[0] <= l[1]))
      throw InputError(ctx.file, At(where + ".limits", n["limits"]),
                       "lower limit above the upper limit");
    j.lower = l[0];
    j.upper = l[1];
  }
  if (n["zero_offset"]) j.zero_offset = AsDouble(ctx, n["zero_offset"], where + ".zero_offset");
  if (const YAML::Node a = n["ackermann"])
    j.ackermann = ReadAckermann(ctx, a, where + ".ackermann");
  if (const YAML::Node a = n["mimic"]) {
    const std::string at = where + ".mimic";
    OnlyKeys(ctx, a, at, {"source", "multiplier", "offset"});
    kinematics::LinearMimic m;
    m.source = AsString(ctx, Require(ctx, a, at, {"source"}), at + ".source");
    if (a["multiplier"]) m.multiplier = AsDouble(ctx, a["multiplier"], at + ".multiplier");
    if (a["offset"]) m.offset = AsDouble(ctx, a["offset"], at + ".offset");
    j.mimic = m;
  }
  return j;
}

}  // namespace internal

namespace {
using internal::AsPose;
using internal::AsString;
using internal::At;
using internal::OnlyKeys;
using internal::ReadJoint;
using internal::ReadLink;
using internal::Require;
using internal::YamlCtx;

RoverModel ReadRoverUnguarded(const std::string& text, const std::string& source_name,
                              const std::string& base_dir) {
  const YamlCtx ctx{source_name};
  const YAML::Node root = internal::LoadYaml(text, source_name);
  OnlyKeys(ctx, root, "", {"name", "camera", "cam_from_mount", "state", "links", "joints"});
  RoverModel rover;
  rover.name = root["name"] ? AsString(ctx, root["name"], "name") : "rover";
  rover.camera_file = internal::CameraPath(ctx, root, base_dir);
  rover.cam_from_mount = AsPose(ctx, Require(ctx, root, "", {"cam_from_mount"}), "cam_from_mount");
  const YAML::Node st = Require(ctx, root, "", {"state"});
  if (!st.IsSequence())
    throw InputError(ctx.file, At("state", st), "expected a list of joint names");
  for (std::size_t i = 0; i < st.size(); ++i)
    rover.state_names.push_back(AsString(ctx, st[i], "state[" + std::to_string(i) + "]"));
  const YAML::Node links = Require(ctx, root, "", {"links"});
  if (!links.IsSequence())
    throw InputError(ctx.file, At("links", links), "expected a list of links");
  for (std::size_t i = 0; i < links.size(); ++i)
    rover.links.push_back(ReadLink(ctx, links[i], "links[" + std::to_string(i) + "]"));
  const YAML::Node joints = Require(ctx, root, "", {"joints"});
  if (!joints.IsSequence())
    throw InputError(ctx.file, At("joints", joints), "expected a list of joints");
  for (std::size_t i = 0; i < joints.size(); ++i)
    rover.joints.push_back(ReadJoint(ctx, joints[i], "joints[" + std::to_string(i) + "]"));
  const std::string problem = rover.Finalize();
  if (!problem.empty()) throw InputError(source_name, "", problem);
  return rover;
}
}  // namespace

RoverModel ReadRoverFromString(const std::string& text, const std::string& source_name,
                               const std::string& base_dir) {
  return internal::GuardYaml(source_name,
                             [&] { return ReadRoverUnguarded(text, source_name, base_dir); });
}

RoverModel ReadRover(const std::string& path) {
  const std::string dir = std::filesystem::path(path).parent_path().string();
  return ReadRoverFromString(internal::ReadFile(path), path, dir.empty() ? "." : dir);
}

RoverSetup ReadRoverSetup(const std::string& rover_path) {
  RoverSetup s;
  s.rover = ReadRover(rover_path);
  s.camera = ReadCamera(s.rover.camera_file);
  return s;
}

namespace {

using internal::FormatDouble;
using internal::FormatList;

std::string Vec(const Vec3d& v) { return FormatList({v[0], v[1], v[2]}); }
std::string Rgb(const std::array<double, 3>& c) { return FormatList({c[0], c[1], c[2]}); }

std::string Pose(const kinematics::Rigid3d& p) {
  return "{translation: " + Vec(p.t) +
         ", rotation: " + Vec(kinematics::AngleAxisFromRotation(p.R)) + "}";
}

}  // namespace

std::string WriteRoverToString(const RoverModel& rover, const std::string& camera_path) {
  std::string s = "# optikin rover model (docs/rover-model.md)\n";
  s += "name: " + rover.name + "\n";
  s += "camera: " + camera_path + "\n";
  s += "cam_from_mount: " + Pose(rover.cam_from_mount) + "\n";
  s += "state: [";
  for (std::size_t i = 0; i < rover.state_names.size(); ++i)
    s += (i ? ", " : "") + rover.state_names[i];
  s += "]\nlinks:\n";
  for (const auto& l : rover.links) {
    s += "  - name: " + l.name + "\n";
    if (!l.boxes.empty()) {
      s += "    boxes:\n";
      for (const auto& b : l.boxes)
        s += "      - {size: " + Vec(b.size) + ", pose: " + Pose(b.link_from_box) +
             ", rgb: " + Rgb(b.rgb) + "}\n";
    }
    if (!l.cylinders.empty()) {
      s += "    cylinders:\n";
      for (const auto& c : l.cylinders)
        s += "      - {radius: " + FormatDouble(c.radius) + ", length: " + FormatDouble(c.length) +
             ", pose: " + Pose(c.link_from_cylinder) + ", rgb: " + Rgb(c.rgb) + "}\n";
    }
    if (!l.spheres.empty()) {
      s += "    spheres:\n";
      for (const auto& c : l.spheres)
        s += "      - {radius: " + FormatDouble(c.radius) + ", position: " + Vec(c.p_in_link) +
             ", rgb: " + Rgb(c.rgb) + "}\n";
    }
    if (!l.tags.empty()) {
      s += "    tags:\n";
      for (const auto& t : l.tags)
        s += "      - {family: " + t.family + ", id: " + std::to_string(t.id) +
             ", size: " + FormatDouble(t.size) + ", pose: " + Pose(t.link_from_tag) + "}\n";
    }
    if (!l.colour_markers.empty()) {
      s += "    colour_markers:\n";
      for (const auto& m : l.colour_markers)
        s += "      - {name: " + (m.name.empty() ? std::string("\"\"") : m.name) +
             ", position: " + Vec(m.p_in_link) + ", normal: " + Vec(m.normal_in_link) +
             ", radius: " + FormatDouble(m.radius) + ", rgb: " + Rgb(m.rgb) + "}\n";
    }
    if (l.wheel) {
      s += "    wheel: {radius: " + FormatDouble(l.wheel->radius) +
           ", width: " + FormatDouble(l.wheel->width) +
           ", grousers: " + std::to_string(l.wheel->grousers) +
           ", tread_scale: " + FormatDouble(l.wheel->tread_scale) + "}\n";
    }
    if (!l.correction_markers.empty()) {
      s += "    correction_markers:\n";
      for (const auto& c : l.correction_markers)
        s += "      - {angle: " + FormatDouble(c.angle) + ", length: " + FormatDouble(c.length) +
             ", width: " + FormatDouble(c.width) + "}\n";
    }
  }
  s += "joints:\n";
  for (const auto& j : rover.joints) {
    const char* type = j.type == kinematics::JointType::kRevolute    ? "revolute"
                       : j.type == kinematics::JointType::kPrismatic ? "prismatic"
                                                                     : "fixed";
    s += "  - name: " + j.name + "\n    type: " + type + "\n    parent: " + j.parent +
         "\n    child: " + j.child + "\n";
    s += "    origin: " + Pose(j.parent_from_joint) + "\n";
    if (j.movable()) s += "    axis: " + Vec(j.axis) + "\n";
    if (std::isfinite(j.lower) && std::isfinite(j.upper))
      s += "    limits: " + FormatList({j.lower, j.upper}) + "\n";
    if (j.zero_offset != 0.0) s += "    zero_offset: " + FormatDouble(j.zero_offset) + "\n";
    if (j.ackermann)
      s += "    ackermann: {source: " + j.ackermann->source +
           ", icr_y: " + FormatDouble(j.ackermann->icr_y) +
           ", wheel_x: " + FormatDouble(j.ackermann->wheel_x) + "}\n";
    if (j.mimic)
      s += "    mimic: {source: " + j.mimic->source +
           ", multiplier: " + FormatDouble(j.mimic->multiplier) +
           ", offset: " + FormatDouble(j.mimic->offset) + "}\n";
  }
  return s;
}

void WriteRover(const RoverModel& rover, const std::string& path, const std::string& camera_path) {
  internal::WriteFileAtomic(path, WriteRoverToString(rover, camera_path));
}

}  // namespace optikin::io
