// libFuzzer target: ROS 1 bags through Debian's rosbag_storage (src/bag/ros1.cc) and the ROS 1
// message decoding, on the bytes of a .bag file.
#include "bag_common.h"
#include "temp_file.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const optikin::fuzz::TempFile file(data, size, ".bag");
  try {
    std::unique_ptr<optikin::bag::Bag> b = optikin::bag::OpenRos1Bag(file.path());
    optikin::fuzz::Exercise(*b);
  } catch (const optikin::Error&) {
  }
  return 0;
}
