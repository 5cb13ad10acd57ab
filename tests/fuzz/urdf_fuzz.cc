// libFuzzer target: the URDF import (docs/rover-model.md, "From a URDF"): a URDF and a markers
// file, the text split at the first line "---" (URDF before, markers after). The first byte is
// ignored (kept so that every target's inputs look alike). An import either succeeds or throws
// optikin::Error; what it gives must write as a rover file that reads back with the same links,
// joints and state, and run its forward kinematics at the zero state.
#include <string>
#include <vector>

#include "fuzz.h"
#include "optikin/core/error.h"
#include "optikin/io/rover_io.h"
#include "optikin/io/urdf_import.h"
#include "optikin/kinematics/rover_model.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace io = optikin::io;
  namespace kin = optikin::kinematics;
  optikin::fuzz::Input in;
  if (!optikin::fuzz::Split(data, size, &in)) return 0;
  const std::size_t cut = in.text.find("\n---\n");
  const std::string urdf = cut == std::string::npos ? in.text : in.text.substr(0, cut);
  const std::string markers =
      cut == std::string::npos ? "camera: c.yaml\ncamera_link: x\n" : in.text.substr(cut + 5);
  io::UrdfImport im;
  try {
    im = io::ImportUrdfFromStrings(urdf, "robot.urdf", markers, "markers.yaml", "/nonexistent");
  } catch (const optikin::Error&) {
    return 0;
  }
  std::vector<kin::Rigid3d> poses;
  std::vector<double> q(std::size_t(im.rover.num_states()), 0.0);
  kin::ForwardKinematics(im.rover, q.data(), &poses);
  const std::string written = io::WriteRoverToString(im.rover, "camera.yaml");
  try {
    const kin::RoverModel back = io::ReadRoverFromString(written, "rewritten", "/nonexistent");
    if (back.links.size() != im.rover.links.size() ||
        back.joints.size() != im.rover.joints.size() || back.state_names != im.rover.state_names)
      optikin::fuzz::Fail("the imported rover changed on a round trip", written);
  } catch (const optikin::Error& e) {
    optikin::fuzz::Fail((std::string("an imported rover does not read back: ") + e.what()).c_str(),
                        written);
  }
  return 0;
}
