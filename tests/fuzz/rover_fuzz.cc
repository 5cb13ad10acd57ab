// libFuzzer target: the rover file reader (docs/rover-model.md). The first byte is ignored (kept
// so that every target's inputs look alike). A rover that reads must write back and read again
// with the same links, joints and state, and its forward kinematics must run at the zero state
// and at the joints' limits.
#include <cmath>
#include <string>
#include <vector>

#include "fuzz.h"
#include "optikin/core/error.h"
#include "optikin/io/rover_io.h"
#include "optikin/kinematics/rover_model.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace io = optikin::io;
  namespace kin = optikin::kinematics;
  optikin::fuzz::Input in;
  if (!optikin::fuzz::Split(data, size, &in)) return 0;
  kin::RoverModel rover;
  try {
    rover = io::ReadRoverFromString(in.text, "rover.yaml", "/nonexistent");
  } catch (const optikin::Error&) {
    return 0;
  }
  std::vector<kin::Rigid3d> poses;
  std::vector<double> q(std::size_t(rover.num_states()), 0.0);
  kin::ForwardKinematics(rover, q.data(), &poses);
  for (std::size_t j = 0; j < rover.joints.size(); ++j) {
    const int s = rover.joint_state_index[j];
    // At the upper limit where there is a finite one (the state is the joint less its offset).
    if (s >= 0 && std::isfinite(rover.joints[j].upper))
      q[std::size_t(s)] = rover.joints[j].upper - rover.joints[j].zero_offset;
  }
  kin::ForwardKinematics(rover, q.data(), &poses);
  const std::string written = io::WriteRoverToString(rover, "camera.yaml");
  try {
    const kin::RoverModel back = io::ReadRoverFromString(written, "rewritten", "/nonexistent");
    if (back.links.size() != rover.links.size() || back.joints.size() != rover.joints.size() ||
        back.state_names != rover.state_names)
      optikin::fuzz::Fail("the rover changed on a round trip", written);
  } catch (const optikin::Error& e) {
    optikin::fuzz::Fail("a rover that read does not read back once written",
                        std::string(e.what()) + "\n--- written:\n" + written);
  }
  return 0;
}
