// The pieces of the rover file's YAML that other readers of rover descriptions share: the URDF
// import's markers file (urdf_import.cc) reads its links' markers and its joints' extensions
// with them, so both files spell a tag, a wheel or an Ackermann joint the same way.
#pragma once

#include <yaml-cpp/yaml.h>

#include <initializer_list>
#include <string>

#include "optikin/kinematics/rover_model.h"
#include "yaml_util.h"

namespace optikin::io::internal {

// InputError naming the key unless every key of `map` is in `allowed`.
void OnlyKeys(const YamlCtx& ctx, const YAML::Node& map, const std::string& where,
              std::initializer_list<const char*> allowed);
kinematics::Rigid3d AsPose(const YamlCtx& ctx, const YAML::Node& n, const std::string& key);
// What a link carries (boxes, tags, colour_markers, wheel, correction_markers) from `n` into
// `link`; `where` is the key path for errors. The caller checks `n`'s keys.
void ReadLinkContents(const YamlCtx& ctx, const YAML::Node& n, const std::string& where,
                      kinematics::Link* link);
kinematics::Link ReadLink(const YamlCtx& ctx, const YAML::Node& n, const std::string& where);
kinematics::Joint ReadJoint(const YamlCtx& ctx, const YAML::Node& n, const std::string& where);
// `ackermann: {source, icr_y, wheel_x}` at key path `at`.
kinematics::AckermannMimic ReadAckermann(const YamlCtx& ctx, const YAML::Node& a,
                                         const std::string& at);
// The file's required `camera` entry, resolved relative to `base_dir` unless absolute.
std::string CameraPath(const YamlCtx& ctx, const YAML::Node& root, const std::string& base_dir);

}  // namespace optikin::io::internal
