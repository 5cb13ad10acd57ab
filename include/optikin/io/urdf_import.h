// A rover model from the URDF a rover team already has (parsed by liburdfdom) and a markers
// file that says what URDF cannot: which link is the camera, which joints are the state, the
// tags, colour markers, wheels and correction markers on the links, and optikin's Ackermann
// joints (docs/rover-model.md, "From a URDF"). `optikin rover import` writes it as a rover file.
#pragma once

#include <string>
#include <vector>

#include "optikin/kinematics/rover_model.h"

namespace optikin::io {

struct UrdfImport {
  kinematics::RoverModel rover;       // finalised; camera_file resolved as ReadRover does
  std::vector<std::string> warnings;  // what was left out (meshes, cylinders, spheres), one each
};

// Links and joints from `urdf_path`: revolute, continuous (a revolute without limits),
// prismatic and fixed joints with their origins, axes and limits; <mimic> as a linear mimic.
// Box visuals become the rover's boxes (drawn and occluding). The root link, or the markers
// file's `mount`, becomes `mount`. Throws InputError naming the file and key (the URDF's
// parser's own message included), IoError.
UrdfImport ImportUrdf(const std::string& urdf_path, const std::string& markers_path);
UrdfImport ImportUrdfFromStrings(const std::string& urdf_xml, const std::string& urdf_name,
                                 const std::string& markers_yaml, const std::string& markers_name,
                                 const std::string& base_dir = ".");

}  // namespace optikin::io
