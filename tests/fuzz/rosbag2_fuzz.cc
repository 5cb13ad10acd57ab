// libFuzzer target: rosbag2's sqlite3 storage (src/bag/rosbag2_sqlite.cc), on the bytes of a .db3
// file.
#include "bag_common.h"
#include "temp_file.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const optikin::fuzz::TempFile file(data, size, ".db3");
  try {
    std::unique_ptr<optikin::bag::Bag> b = optikin::bag::OpenRosbag2Sqlite(file.path());
    optikin::fuzz::Exercise(*b);
  } catch (const optikin::Error&) {
  }
  return 0;
}
